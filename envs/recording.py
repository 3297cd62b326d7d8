"""The file of a recorded teaching session: one line per time the agent heard its teacher.

``signals.csv`` (written by ``sgxcs teach``, read back by :class:`envs.teacher.RecordedTeacher`)
has the columns :data:`COLUMNS`:

- ``call``: 0-based index of the teacher call (the learning step) in the session;
- ``problem``, ``step``: the problem (0-based, as in ``trials.csv``) and the step within it;
- ``time``: Unix time at which the signal was given (or the wait ended without one);
- ``waited_s``: seconds the person took from seeing the state to the signal;
- ``colour``, ``shape``, ``gaze``: the task state the person saw (0-based, as the env's);
- ``head``: ``nod``, ``shake`` or ``none`` (no signal); ``pointing``: 0-based button, empty
  when ``head`` is ``none``;
- ``action``: the action the agent took next (0 = press, i = gaze at button i - 1).

Lines are appended whole; a last line without its newline (torn by a crash) is not part of the
recording and :func:`read_signal_log` leaves it out.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from envs.signals import HEADS, Signal

COLUMNS = (
    "call", "problem", "step", "time", "waited_s", "colour", "shape", "gaze", "head", "pointing",
    "action",
)  # fmt: skip
NONE = "none"
FILENAME = "signals.csv"


@dataclass(frozen=True)
class SignalRecord:
    """One teacher call of a session: what the person saw, said and what the agent did next."""

    call: int
    problem: int
    step: int
    time: float
    waited_s: float
    state: tuple[int, int, int]  # (colour, shape, gaze)
    signal: Signal | None
    action: int

    def line(self) -> str:
        """The record as one CSV line (with its newline)."""
        head = NONE if self.signal is None else self.signal.head
        pointing = "" if self.signal is None else str(self.signal.pointing)
        values = [self.call, self.problem, self.step, f"{self.time:.3f}", f"{self.waited_s:.3f}",
                  *self.state, head, pointing, self.action]  # fmt: skip
        return ",".join(str(v) for v in values) + "\n"


def header() -> str:
    return ",".join(COLUMNS) + "\n"


def log_path(path: str | Path) -> Path:
    """The signals file of a session folder, or ``path`` itself when it is a file."""
    p = Path(path)
    return p / FILENAME if p.is_dir() else p


def parse_line(line: str, where: str) -> SignalRecord:
    """One CSV line of the log; ValueError naming ``where`` (file:line) when malformed."""
    parts = line.rstrip("\n").split(",")
    if len(parts) != len(COLUMNS):
        raise ValueError(
            f"{where}: {len(parts)} fields; expected {len(COLUMNS)}: {','.join(COLUMNS)}"
        )
    row = dict(zip(COLUMNS, parts))
    try:
        ints = {k: int(row[k]) for k in ("call", "problem", "step", "colour", "shape", "gaze",
                                          "action")}  # fmt: skip
        floats = {k: float(row[k]) for k in ("time", "waited_s")}
    except ValueError as e:
        raise ValueError(f"{where}: not a number ({str(e)[:80]})") from None
    for k, v in ints.items():  # counts and 0-based indices, never past int64 in numpy
        if not 0 <= v <= 2**53:
            raise ValueError(f"{where}: {k} {v}: expected an integer in 0..2**53")
    for k, v in floats.items():
        if not 0.0 <= v < 1e12:  # seconds (Unix time or a wait); NaN fails too
            raise ValueError(f"{where}: {k} {row[k][:40]!r}: expected seconds >= 0, finite")
    head = row["head"]
    if head == NONE:
        if row["pointing"] != "":
            raise ValueError(f"{where}: head 'none' with pointing {row['pointing']!r}")
        signal = None
    elif head in HEADS:
        try:
            signal = Signal(head, int(row["pointing"]))
        except ValueError as e:
            raise ValueError(f"{where}: pointing {row['pointing']!r} ({e})") from None
    else:
        raise ValueError(f"{where}: head {head!r}; expected one of {(*HEADS, NONE)}")
    return SignalRecord(
        ints["call"], ints["problem"], ints["step"], floats["time"], floats["waited_s"],
        (ints["colour"], ints["shape"], ints["gaze"]), signal, ints["action"],
    )  # fmt: skip


def read_signal_log(path: str | Path) -> list[SignalRecord]:
    """The records of a session's ``signals.csv`` (or of its folder), in call order.

    A torn last line is left out; any other malformed line, a wrong header or calls out of
    order is a ValueError naming the file and line.
    """
    p = log_path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no recorded session here (expected a {FILENAME})")
    text = p.read_text()
    lines = text.split("\n")
    complete = lines[:-1]  # the piece after the last newline is empty, or a torn line
    if not complete or complete[0] + "\n" != header():
        raise ValueError(f"{p}: not a signals log; expected the header {header().strip()!r}")
    records = []
    for i, line in enumerate(complete[1:], start=2):
        r = parse_line(line, f"{p}:{i}")
        if r.call != len(records):
            raise ValueError(f"{p}:{i}: call {r.call}; expected {len(records)} (calls in order)")
        records.append(r)
    return records
