"""A run folder's lock and its record of what it holds.

One writer at a time: every command that writes a folder (``sgxcs run``, ``reproduce``,
``compare``, ``sweep``, ``figures``, ``teach``) holds an exclusive ``flock`` on its ``.lock`` file
(released when the process dies, even by SIGKILL). A completed run is one whose ``summary.json``
records its config, its seed and, for every file it wrote, the size and SHA-256 (and the row
count of ``trials.csv``), and whose files still match: anything else is not trusted (``verify``;
``resume_check`` and ``trusted`` are the one rule of a reproduction and a study: a resume redoes
a damaged run saying so, a reader refuses it naming the file).

Every folder a command writes says what it is in ``.sgxcs.json`` (``claim``): a run, a study
(``sgxcs sweep``), a reproduction or a teaching session, and for a run of a study or a
reproduction, the folder that owns it; a writer refuses a folder of another kind or owner before
any work (``check_claim``). Folders of older sgxcs versions, without the mark, are known by the
files each kind writes. ``check_output_folder`` / ``check_output_file`` refuse, before any
work, an output that could not be written.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

LOCK = ".lock"
SUMMARY = "summary.json"
TRIALS = "trials.csv"
PARTIAL = "trials.csv.partial"
MARK = ".sgxcs.json"

# What a folder is, by the kind its writer marked it with; folders written before the mark
# existed are known by the file each kind writes (checked in this order).
KINDS = ("study", "reproduction", "teaching session", "run")
_SIGNS = (
    ("study", "sweep.json"),
    ("reproduction", "reproduction.json"),
    ("teaching session", "session.json"),
    ("run", SUMMARY),
    ("run", TRIALS),
    ("run", PARTIAL),
)
_COMMANDS = {
    "study": "sgxcs sweep",
    "reproduction": "sgxcs reproduce / compare",
    "teaching session": "sgxcs teach",
    "run": "sgxcs run",
}


@contextlib.contextmanager
def locked(path: Path, block: bool = True):
    """An exclusive ``flock`` on ``path`` for the duration (released when the process dies).

    ``block=False``: refuse at once, naming the folder, when another holder has it (another
    process, or another open of the file in this one)."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as e:
        raise ValueError(f"{path.parent}: cannot write there ({e.strerror})") from e
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if block else fcntl.LOCK_NB))
        except BlockingIOError as e:
            raise ValueError(
                f"{path.parent}: another sgxcs command (run, reproduce, compare, sweep or "
                "figures) is writing there; wait for it to finish or choose another folder"
            ) from e
        yield
    finally:
        os.close(fd)


def kind_of(folder: Path) -> tuple[str | None, str | None]:
    """What ``folder`` holds: ``(kind, part_of)``, from its mark (``part_of``: the folder of
    the study or reproduction that owns it, relative to it), else from the files a kind writes;
    ``(None, None)`` for a folder no sgxcs command has written. A mark that is not ours is
    refused naming it."""
    folder = Path(folder)
    path = folder / MARK
    try:
        text = path.read_text()
    except FileNotFoundError:
        text = None
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: unreadable ({e}); expected an sgxcs folder mark") from e
    if text is not None:
        try:
            mark = json.loads(text)
        except json.JSONDecodeError:
            mark = None
        if (
            not isinstance(mark, dict)
            or mark.get("kind") not in KINDS
            or not isinstance(mark.get("part_of"), str | None)
        ):
            raise ValueError(
                f"{path}: not an sgxcs folder mark (expected {{\"kind\": one of {list(KINDS)}, "
                f"\"part_of\": a folder or null}}); remove it if the folder is yours"
            )
        return mark["kind"], mark["part_of"]
    for kind, name in _SIGNS:
        if (folder / name).exists():
            return kind, (_legacy_owner(folder) if kind == "run" else None)
    return None, None


def _legacy_owner(folder: Path) -> str | None:
    """The owner of an unmarked run folder of an older sgxcs: the study or reproduction whose
    ``runs/<name>/seed<k>`` it is (``../../..``), else None (a run of its own)."""
    if folder.parent.parent.name != "runs" or not folder.name.startswith("seed"):
        return None
    root = folder.parent.parent.parent
    with contextlib.suppress(ValueError):
        if kind_of(root)[0] in ("study", "reproduction"):
            return os.path.join(os.pardir, os.pardir, os.pardir)
    return None


def check_claim(folder: Path, kind: str, part_of: Path | None = None) -> bool:
    """Refuse ``folder`` for a ``kind`` folder (owned by the study or reproduction in
    ``part_of``, when given), naming what it holds, when it holds another kind or belongs to
    another owner; nothing is written. True when the folder has no mark yet (``claim`` writes
    it). Call it before any work, and ``claim`` again under the folder's lock."""
    if kind not in KINDS:
        raise ValueError(f"folder kind {kind!r}: expected one of {list(KINDS)}")
    folder = Path(folder)
    if not folder.is_dir():
        return True
    found, owner = kind_of(folder)
    want = None if part_of is None else os.path.relpath(Path(part_of), folder)
    if found is not None and found != kind:
        raise ValueError(
            f"{folder}: holds a {found} (written by {_COMMANDS[found]}), not a {kind}; "
            "choose another --out or remove that folder"
        )
    if found is not None and owner != want:
        whose = (
            f"the {_owner_kind(folder, owner)} in {os.path.normpath(folder / owner)}"
            if owner
            else "no study (it was written on its own)"
        )
        raise ValueError(
            f"{folder}: this {kind} belongs to {whose}; choose another --out or remove that folder"
        )
    return not (folder / MARK).exists()


def claim(folder: Path, kind: str, part_of: Path | None = None) -> None:
    """Mark ``folder`` as a ``kind`` folder (owned by the study or reproduction in ``part_of``,
    when given), or refuse it as ``check_claim`` does. Call it while holding the folder's lock,
    before any other write."""
    if check_claim(folder, kind, part_of):
        from sgxcs.files import write_json_atomic

        want = None if part_of is None else os.path.relpath(Path(part_of), Path(folder))
        write_json_atomic(Path(folder) / MARK, {"kind": kind, "part_of": want})


def _owner_kind(folder: Path, owner: str) -> str:
    with contextlib.suppress(ValueError):
        found, _ = kind_of(folder / owner)
        if found is not None:
            return found
    return "study"


def _nearest(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists (where a new file or folder would go)."""
    path = Path(os.path.abspath(path))
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def check_output_folder(folder: Path, what: str = "--out") -> Path:
    """Refuse, before any work, a folder that could not be written: one that is a file, lies
    under a file, or whose nearest existing folder is not writable; ``what`` names the option
    that gave it. Nothing is created."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"{what} {folder}: is a file; expected a folder")
    near = _nearest(folder)
    if not near.is_dir():
        raise ValueError(f"{what} {folder}: {near} is a file; expected a folder there")
    if not _writable(near):
        which = "the folder" if near == Path(os.path.abspath(folder)) else f"{near}"
        raise ValueError(f"{what} {folder}: {which} is not writable")
    return folder


def _writable(folder: Path) -> bool:
    """May this process create files in ``folder`` (its permissions, a read-only mount)?"""
    try:
        readonly = bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
    except OSError:
        readonly = False
    return not readonly and os.access(folder, os.W_OK | os.X_OK)


def check_output_file(path: Path, what: str) -> Path:
    """Refuse, before any work, a file that could not be written: a folder where the file is
    expected, a file where a folder of its path is expected, or a folder that is not writable;
    ``what`` names the option that gave it (``--json``). Nothing is created."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{what} {path}: is a folder; expected a file")
    near = _nearest(path.parent)
    if not near.is_dir():
        raise ValueError(f"{what} {path}: {near} is a file; expected a folder there")
    if not _writable(near):
        raise ValueError(f"{what} {path}: {near} is not writable")
    return path


def prepare(folder: Path, what: str = "--out") -> Path:
    """``folder``, created if needed; one that is a file, lies under a file or cannot be
    written is refused naming ``what`` (the option that gave it)."""
    folder = check_output_folder(Path(folder), what)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"{what} {folder}: cannot create the folder ({e.strerror})") from e
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"{what} {folder}: the folder is not writable")
    return folder


def remove_stale(folder: Path) -> None:
    """Remove what a killed writer may have left in ``folder``: temporary files (``.*.tmp``)
    and a partial ``trials.csv.partial``. Call it only while holding the folder's lock."""
    for p in list(folder.glob(".*.tmp")) + [folder / PARTIAL]:
        with contextlib.suppress(FileNotFoundError):
            p.unlink()


def forget(folder: Path) -> None:
    """Unmark a run before it is redone: its ``summary.json`` goes first, so the folder never
    looks complete while it holds files of two runs, then every file it records (a model file
    the new run does not write must not stay behind) and ``trials.csv``."""
    folder = Path(folder)
    names = {TRIALS}
    with contextlib.suppress(OSError, UnicodeDecodeError, ValueError, AttributeError):
        names |= set(json.loads((folder / SUMMARY).read_text()).get("files", {}))
    for name in [SUMMARY, *sorted(names)]:
        if isinstance(name, str) and os.sep not in name and not name.startswith("."):
            with contextlib.suppress(FileNotFoundError, IsADirectoryError):
                (folder / name).unlink()


# -- the record -------------------------------------------------------------------------------


def file_record(path: Path, rows: bool = False) -> dict[str, Any]:
    """Size and SHA-256 of ``path`` (and its number of data rows under a header line)."""
    h = hashlib.sha256()
    size = lines = 0
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
            size += len(block)
            lines += block.count(b"\n")
    out: dict[str, Any] = {"bytes": size, "sha256": h.hexdigest()}
    if rows:
        out["rows"] = max(lines - 1, 0)
    return out


def record(files: dict[str, Path]) -> dict[str, Any]:
    """The ``files`` entry of a run's summary: final name -> its record (``trials.csv`` with
    its row count); ``files`` maps each final name to the file that holds the content now."""
    return {name: file_record(path, rows=name == TRIALS) for name, path in files.items()}


@dataclass
class Check:
    """What a folder holds: ``none`` (no completed run), ``ok`` (a verified run of the config
    and seed asked for; ``summary`` is its summary), ``other`` (a verified run of another
    config or seed) or ``bad`` (a run whose files do not match its record); ``why`` names the
    file at fault."""

    status: str
    summary: dict[str, Any] | None = None
    why: str = ""


def verify(folder: Path, config: dict[str, Any], seed: int) -> Check:
    """Is ``folder`` a completed run of ``config`` and ``seed`` whose files match its record?"""
    folder = Path(folder)
    path = folder / SUMMARY
    if not path.exists():
        return Check("none")
    try:
        summary = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        return Check("bad", why=f"{path}: not a readable summary ({e})")
    files = summary.get("files") if isinstance(summary, dict) else None
    if not isinstance(files, dict) or TRIALS not in files:
        return Check("bad", why=f"{path}: records no checksum of {TRIALS} (an older sgxcs?)")
    for name, rec in files.items():
        p = folder / name
        if not isinstance(rec, dict) or os.sep in name or name.startswith("."):
            return Check("bad", why=f"{path}: a bad record of {name!r}")
        if not p.is_file():
            return Check("bad", why=f"{p}: missing, though {path} records it")
        try:
            now = file_record(p, rows=name == TRIALS)
        except OSError as e:
            return Check("bad", why=f"{p}: unreadable ({e.strerror})")
        if now != rec:
            what = (
                f"{now['rows']} rows where {rec.get('rows')} are recorded"
                if name == TRIALS and now.get("rows") != rec.get("rows")
                else "its checksum differs from the one recorded"
            )
            return Check("bad", why=f"{p}: {what} in {path}")
    wall = summary.get("wall_s")
    if not is_number(wall) or wall < 0:
        return Check("bad", why=f"{path}: wall_s={wall!r}; expected a number of seconds >= 0")
    if not isinstance(summary.get("headline"), dict):
        return Check("bad", why=f"{path}: headline={summary.get('headline')!r}; expected a table")
    run = config.get("run") if isinstance(config, dict) else None
    problems = run.get("problems") if isinstance(run, dict) else None
    if files[TRIALS].get("rows") != summary.get("problems") or (
        summary.get("config") == config and summary.get("problems") != problems
    ):
        return Check("bad", why=f"{folder / TRIALS}: not the {problems} rows of a complete run")
    if summary.get("config") != config or summary.get("seed") != seed:
        return Check("other", summary, f"{path}: a run of another config or seed")
    return Check("ok", summary)


_KINDS_OF_VALUE = {
    "count": "an integer >= 0",
    "seconds": "a number of seconds >= 0",
    "number": "a finite number",
    "table": "a table",
    "list": "a list",
}


def need(table: Any, key: str, kind: str, path: Path, where: str = "") -> Any:
    """``table[key]`` when it is a ``kind`` (see ``_KINDS_OF_VALUE``), else a ValueError naming
    the file ``path`` and the field ``where + key``: what every reader of a stored record
    (timing.json, a sweep's records) checks before it uses a value."""
    value = table.get(key, "<missing>") if isinstance(table, dict) else "<missing>"
    ok = {
        "count": lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 0,
        "seconds": lambda v: is_number(v) and v >= 0,
        "number": is_number,
        "table": lambda v: isinstance(v, dict),
        "list": lambda v: isinstance(v, list),
    }[kind](value)
    if not ok:
        raise ValueError(f"{path}: {where}{key}={value!r}; expected {_KINDS_OF_VALUE[kind]}")
    return value


def read_record(path: Path) -> dict[str, Any] | None:
    """A stored JSON record (``timing.json``): None when there is none; one that is not a
    JSON table is refused naming it."""
    try:
        record = json.loads(Path(path).read_text())
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: not valid JSON ({e}); remove it to start it afresh") from e
    if not isinstance(record, dict):
        raise ValueError(f"{path}: {record!r:.60}; expected a table")
    return record


def is_number(v: Any) -> bool:
    """A finite int or float (not a bool): what a stored count or time must be."""
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


# -- one rule for the runs of a study or a reproduction ---------------------------------------


def resume_check(folder: Path, config: dict[str, Any], seed: int, log: Any = None) -> Check:
    """``verify`` for a resume (``sgxcs reproduce``, ``sgxcs sweep``): a damaged run is said in
    one line through ``log`` (default: stderr), and the caller redoes it."""
    check = verify(folder, config, seed)
    if check.status == "bad":
        (log or _stderr)(f"sgxcs: {check.why}; redoing the run")
    return check


def trusted(
    folder: Path, config: dict[str, Any], seed: int, redo: str, other: str | None = None
) -> dict[str, Any] | None:
    """The summary of the verified run of ``config`` and ``seed`` in ``folder`` for a reader
    (``sgxcs figures``), None when it is not done yet; a damaged run, or one of another config
    or seed, is refused naming the file at fault and ``redo`` (what redoes it; ``other``, when
    given, for a run of another config or seed)."""
    check = verify(folder, config, seed)
    if check.status in ("bad", "other"):
        what = other if check.status == "other" and other is not None else redo
        raise ValueError(f"{check.why}; not trusted: {what}")
    return check.summary


def _stderr(message: str) -> None:
    import sys

    print(message, file=sys.stderr, flush=True)
