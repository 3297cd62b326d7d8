"""A teaching session: the agent of a config learns the button task with a person as its teacher.

The agent runs in its own thread through the runner's own pieces (``experiments.run.build.build``,
``experiments.run.loop.iterate`` / ``run_problem``), so a session is a run whose teacher is the
person. At every learning step the teacher is asked for a signal: the session shows the state
and waits for the person (up to ``delay`` seconds, or until a signal when
``advance_on_signal``), then goes on with the signal or without one. Messages from the page
(:meth:`Session.message`) follow the session's message protocol (``experiments.teach.messages``):
checked, then applied or refused with a :class:`MessageError` that changes nothing.

A reopened session replays its recorded signals through the same code (the run is
deterministic for a config, a seed and the signals), checks that the replay gives the recorded
trials, and then goes on live: nothing the person did is lost when the server is killed. Nothing
is written until the replay has matched the recording to the end (every recorded trial and
signal): a replay that diverges (:class:`ReplayError`) or is interrupted leaves the folder as it
was.

Practice between lessons: with ``ask_for_help`` (the command's ``--ask-for-help``, the config's
``[teacher] ask_for_help``, or the page), a learning step whose task state the contingency knows
runs at once without the person (``PersonTeacher``), so the robot practises at full speed and
waits only where it needs them. The page is then told of the board, the models and the progress
at most every :data:`PUBLISH_S` / :data:`MODELS_S` seconds (a step put to the person at once),
and the models are saved at most every :data:`SAVE_S` (every line of signals.csv and trials.csv
is still written as it happens). The session ends when the robot has converged
(``stop_at_convergence``), with its summary in the folder (``experiments.teach.summary``).
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from envs.recording import SignalRecord
from envs.signals import NOD, SHAKE, Signal
from experiments.run.build import Run, build
from experiments.run.loop import iterate
from experiments.run.trials import Trial
from experiments.teach import summary as ending
from experiments.teach.build import Watched, check_session, live_config
from experiments.teach.folder import SIGNALS, TRIALS, SessionFolder, replay_config, trial_line
from experiments.teach.messages import Exchange, MessageError, SessionEnded, check_delay, check_flag
from experiments.teach.progress import Progress, practised
from experiments.teach.teacher import PersonTeacher, ReplayError
from experiments.teach.view import action_text, contingency_table, social_rules, state_text
from sgxcs.warm import warm_up

log = logging.getLogger("sgxcs.teach")

RECENT_PROBLEMS = 60
RECENT_SIGNALS = 12
PUBLISH_S, MODELS_S, SAVE_S = 0.05, 0.25, 5.0  # the page's and the folder's pace in practice


class Session:
    """One teaching session over its folder; ``start()`` runs the agent in a thread.

    Thread safety: the agent, the env and the folder are touched only by the session's thread;
    the page's messages and the snapshot go through ``self.exchange`` and its lock.
    """

    def __init__(
        self,
        folder: SessionFolder,
        *,
        delay: float = 10.0,
        advance_on_signal: bool = True,
        ask_for_help: bool | None = None,
        stop_at_convergence: bool = True,
        clock: Callable[[], float] = time.time,
    ) -> None:
        self.folder = folder
        self.config = folder.config
        self.seed = folder.seed
        self.n_buttons = check_session(self.config, self.seed)
        if ask_for_help is None:
            ask_for_help = self.config.get("teacher", {}).get("ask_for_help", False)
        self.stop_at_convergence = check_flag("stop_at_convergence", stop_at_convergence)
        self.exchange = Exchange(self.n_buttons, delay=delay, advance_on_signal=advance_on_signal,
                                 ask_for_help=check_flag("ask_for_help", ask_for_help),
                                 clock=clock)  # fmt: skip
        self._cond = self.exchange.cond  # what the agent's thread publishes goes under it too
        self.status = "starting"  # starting, replaying, waiting, paused, ended, error
        self.reason = ""
        self.replay_failed = False  # the recording was not this session's (ReplayError)
        self._thread: threading.Thread | None = None
        # what the agent's thread publishes (read under the lock)
        self._board: dict[str, Any] = {}
        self._models: dict[str, Any] = {"rules": [], "contingency": None}
        self._progress: dict[str, Any] = {}
        self._recent_problems: collections.deque = collections.deque(maxlen=RECENT_PROBLEMS)
        self._recent_signals: collections.deque = collections.deque(maxlen=RECENT_SIGNALS)
        self._counts = {"asked": 0, "nod": 0, "shake": 0, "none": 0, "practised": 0, "late": 0}
        self._states: dict[str, Any] = {"total": self.n_buttons**2, "unknown": None}
        self._summary: dict[str, Any] | None = None
        # the agent's thread only
        self.run: Run | None = None
        self.teacher: PersonTeacher | None = None
        self._problem = -1
        self._step = 0
        self._last: dict[str, Any] | None = None
        self._count = Progress(int(self.config["run"]["window"]))
        self._all_states: list[tuple[tuple[int, ...], np.ndarray]] = []
        self._published = self._modelled = self._saved = 0.0  # monotonic times
        self._started = time.monotonic()
        self._person_s = 0.0
        self._live = False  # the replay has matched the recording: the folder may be written
        self._matched = 0  # recorded trials the replay has given again

    # -- the page's side ------------------------------------------------------------------------

    def add_listener(self, fn: Callable[[], None]) -> None:
        """``fn()`` is called (from any thread) after every change of the snapshot."""
        self.exchange.add_listener(fn)

    @property
    def version(self) -> int:
        return self.exchange.version

    @property
    def delay(self) -> float:
        return self.exchange.delay

    @property
    def advance_on_signal(self) -> bool:
        return self.exchange.advance_on_signal

    def snapshot(self) -> dict[str, Any]:
        """Everything the page shows, as JSON-ready data."""
        ex = self.exchange
        with self._cond:
            return {
                "version": ex.version,
                "status": "paused" if ex.paused and not ex.ended else self.status,
                "reason": self.reason,
                "config": self.config["run"]["name"],
                "seed": self.seed,
                "folder": str(self.folder.path),
                "n_buttons": self.n_buttons,
                "settings": ex.settings(),
                "board": self._board,
                "wait": ex.wait_view(),
                "progress": self._progress,
                "recent_problems": list(self._recent_problems),
                "signals": {
                    **self._counts,
                    "given": self._counts["nod"] + self._counts["shake"],
                    "recent": list(self._recent_signals),
                },  # fmt: skip
                "states": self._states,
                "stop_at_convergence": self.stop_at_convergence,
                "summary": self._summary,
                **self._models,
            }

    def message(self, msg: Any) -> dict[str, Any]:
        """Apply one message of the page (``Exchange.message``), or raise
        :class:`MessageError` changing nothing."""
        return self.exchange.message(msg)

    # -- running --------------------------------------------------------------------------------

    def start(self) -> None:
        self._thread = threading.Thread(target=self._main, name="sgxcs-teach", daemon=True)
        self._thread.start()

    def end(self) -> None:
        """End the session (from any thread)."""
        self.exchange.end()

    def join(self, timeout: float | None = None) -> bool:
        """Wait for the agent's thread; True when it has finished."""
        if self._thread is not None:
            self._thread.join(timeout)
            return not self._thread.is_alive()
        return True

    @property
    def ended(self) -> bool:
        return self.status in ("ended", "error")

    def _main(self) -> None:
        try:
            reason = self._run()
        except SessionEnded:
            reason = ("ended by the teacher" if self._live
                      else "ended during the replay; the session folder is as it was")  # fmt: skip
        except ReplayError as e:  # the recording is not this session's: nothing was written
            log.error("the session stopped: %s", e)
            self.replay_failed = True
            self._finish("error", f"{e}; the session folder is as it was")
            return
        except Exception as e:  # shown on the page and in the log: the session cannot go on
            log.exception("the session stopped")
            self._finish("error", f"{type(e).__name__}: {e}")
            return
        self._finish("ended", reason)

    def _run(self) -> str:
        """The session's problems, replayed then live; why they stopped (the session's end)."""
        folder = self.folder
        run = build(live_config(self.config), self.seed)
        warm_up()
        self._started = time.monotonic()
        self.teacher = PersonTeacher(folder.records, folder.path, self._go_live, self._ask,
                                     self._practise)  # fmt: skip
        run.teacher = self.teacher
        run.env = Watched(run.env, self)
        self.run = run
        recorded = folder.trial_lines
        if folder.resumed:
            self._set_status("replaying", f"replaying {len(folder.records)} recorded signals")
            log.info("replaying %d recorded signals", len(folder.records))
        else:
            self._go_live(0)
        for i, trial in enumerate(iterate(run)):
            line = trial_line(trial)
            if i < len(recorded):
                if line != recorded[i]:
                    raise ReplayError(
                        f"{folder.path / TRIALS}: problem {i} replays to {line.strip()!r}, "
                        f"recorded {recorded[i].strip()!r}: the session no longer replays"
                    )
                self._matched = i + 1
            elif not self._live:
                raise ReplayError(
                    f"{folder.path / SIGNALS}: the recording goes on past problem {i}, the "
                    f"last of {folder.path / TRIALS}: it is not this session's"
                )
            taught = self._count.asked_now > 0  # the person was asked in this problem
            if i >= len(recorded):
                folder.append_trial(trial, sync=taught)
            converged = self._record_trial(trial)
            if not self.teacher.replaying and i + 1 >= len(recorded):
                self._go_live(self.teacher.calls)
                if taught or time.monotonic() - self._saved >= SAVE_S:
                    folder.save(run, self._progress)
                    self._saved = time.monotonic()
                if converged and self.stop_at_convergence:
                    return (f"the robot has converged: {self._count.window} optimal test "
                            f"problems in a row, at problem {self._count.converged_at}")
            if self.exchange.ended:
                raise SessionEnded
        return "all the config's problems are done"

    def _go_live(self, call: int) -> None:
        """The replay has given the whole recording (every recorded trial and signal, up to
        teacher call ``call``): from now on the folder is written."""
        if self._live:
            return
        recorded = len(self.folder.trial_lines)
        if self._matched < recorded:
            raise ReplayError(
                f"{self.folder.path / SIGNALS}: the recording ends at call {call}, but "
                f"{self.folder.path / TRIALS} records {recorded} problems and the replay has "
                f"given {self._matched}: the recording is cut short"
            )
        self._live = True
        self.folder.begin()
        if self.folder.resumed:
            log.info("the replay matched the recording (%d problems, %d signals)", recorded,
                     len(self.folder.records))  # fmt: skip

    def _finish(self, status: str, reason: str) -> None:
        end = None
        if self._live and self.run is not None and self._count.problems:
            try:
                self._show_board(force=True)
                self._publish_models(force=True)
                self.folder.save(self.run, self._progress)
                end = self._ending(reason)
                self.folder.save_summary(end, ending.curve_svg(end))
            except Exception:  # the per-problem save already holds the last good state
                log.exception("could not save at the end")
        with self._cond:
            self.status, self.reason = status, reason
            self._summary = end
            self.exchange.close()
        log.info("session %s: %s (%s)", status, reason, self._summary_line())
        self.folder.close()

    def _set_status(self, status: str, reason: str = "") -> None:
        with self._cond:
            self.status, self.reason = status, reason
            self.exchange.changed()

    # -- the agent's thread: the teacher's wait -------------------------------------------------

    def _ending(self, reason: str) -> dict[str, Any]:
        """The sitting's summary (``experiments.teach.summary``)."""
        with self._cond:
            counts, states = dict(self._counts), dict(self._states)
        signals = {"given": counts["nod"] + counts["shake"], "nod": counts["nod"],
                   "shake": counts["shake"], "silent": counts["none"], "late": counts["late"]}
        return ending.summary(self._progress, signals, self._count.curve_points(),
                              seconds=time.monotonic() - self._started, person_s=self._person_s,
                              states=states["total"], unknown=len(states["unknown"] or ()),
                              reason=reason, config=self.config["run"]["name"],
                              seed=self.seed)  # fmt: skip

    def _practise(self, call: int, state: tuple[int, ...]) -> SignalRecord:
        """A learning step the robot does without the person (the contingency knows its
        state): no signal, at once."""
        return SignalRecord(call, self._problem, self._step, self.exchange.clock(), 0.0, state,
                            None, -1)  # fmt: skip

    def _ask(self, call: int, state: tuple[int, ...]) -> SignalRecord:
        """Show ``state`` and wait for the person's signal (the live teacher's answer): its
        record, the action still unknown (-1). A late signal kept for ``state`` answers at once."""
        late = self.exchange.take_late(state)
        if late is not None:
            head, pointing, at = late
            with self._cond:
                self._counts["late"] += 1
            return SignalRecord(call, self._problem, self._step, at, 0.0, state,
                                Signal(head, pointing), -1)  # fmt: skip
        self._publish_models(force=True)
        self._show_board(force=True)

        def opened() -> None:  # under the lock, as the step opens
            if self.status != "waiting":
                self.status, self.reason = "waiting", ""

        head, pointing, end, shown = self.exchange.await_signal(
            call, self._problem, self._step, state, opened
        )
        sig = Signal(head, pointing) if head in (NOD, SHAKE) else None
        return SignalRecord(call, self._problem, self._step, end, end - shown, state, sig, -1)

    # -- the agent's thread: the env's events ---------------------------------------------------

    def _on_reset(self, obs: Any) -> None:
        self._problem += 1
        self._step = 0
        with self._cond:
            self.teacher.ask_for_help = self.exchange.ask_for_help
        if not self._all_states:  # the layout is the first reset's for the whole run
            env = self.run.env.unwrapped
            self._all_states = [
                ((int(c), int(s), g), self.run.encode_state(np.array((c, s, g), dtype=np.int64)))
                for c, s in zip(env.colours, env.shapes) for g in range(self.n_buttons)
            ]  # fmt: skip
        if not self._replay_quiet():
            self._show_board()

    def _show_board(self, force: bool = False) -> None:
        """The table as the person sees it now: buttons, target, gaze, what the robot did
        (at most every PUBLISH_S seconds unless ``force``)."""
        now = time.monotonic()
        if not force and now - self._published < PUBLISH_S:
            return
        self._published = now
        env = self.run.env.unwrapped
        mode = "explore" if self._problem % 2 == 0 else "exploit"
        board = {
            "problem": self._problem,
            "mode": mode,
            "learning": mode == "explore" or self.config["run"]["exploit_learning"],
            "step": self._step,
            "buttons": [
                {"colour": int(c), "shape": int(s)} for c, s in zip(env.colours, env.shapes)
            ],  # fmt: skip
            "target": int(env.target),
            "gaze": int(env.gaze),
            "last": self._last,
        }
        with self._cond:
            self._board = board
            self.exchange.changed()

    def _before_step(self, action: int) -> None:
        r = self.teacher.take()
        if r is None:
            return
        if r.action not in (-1, action):
            raise ReplayError(
                f"{self.folder.path}: call {r.call} of the recorded session was followed by "
                f"action {r.action}, the replay by {action}: the session no longer replays"
            )
        r = SignalRecord(r.call, r.problem, r.step, r.time, r.waited_s, r.state, r.signal, action)
        if self._live and r.call >= len(self.folder.records):
            self.folder.append_signal(r, sync=not practised(r))
        self._count.step(r)
        if practised(r):
            with self._cond:
                self._counts["practised"] += 1
            return
        self._person_s += r.waited_s
        head = "none" if r.signal is None else r.signal.head
        with self._cond:
            self._counts["asked"] += 1
            self._counts[head] += 1
            self._recent_signals.appendleft({
                "problem": r.problem, "step": r.step, "state": list(r.state), "head": head,
                "pointing": None if r.signal is None else r.signal.pointing,
                "action": action, "action_text": action_text(action),
            })  # fmt: skip

    def _after_step(self, action: int, out: tuple) -> None:
        obs, reward, terminated, truncated, info = out
        self._step += 1
        env = self.run.env.unwrapped
        if action == 0:
            text = (f"pressed button {env.gaze + 1}: "
                    + ("the target, +1000" if info.get("success") else "wrong, -1000"))  # fmt: skip
        else:
            text = f"gazed at button {action}"
        if truncated and not terminated:
            text += " (10 steps: time is up)"
        self._last = {"problem": self._problem, "step": self._step, "action": action,
                      "text": text, "reward": float(reward)}  # fmt: skip
        if not self._replay_quiet():
            self._show_board()

    def _replay_quiet(self) -> bool:
        """While replaying a recording the page is not updated step by step."""
        return self.teacher is not None and self.teacher.replaying

    def _publish_models(self, force: bool = False) -> None:
        """The models and the task states not known yet, for the page (at most every
        MODELS_S seconds unless ``force``)."""
        now = time.monotonic()
        if not force and now - self._modelled < MODELS_S:
            return
        self._modelled = now
        agent = self.run.agent
        models = {"rules": social_rules(agent.social_model, self.n_buttons),
                  "contingency": contingency_table(agent.contingency, self.n_buttons)}  # fmt: skip
        unknown = [state_text(st) for st, x in self._all_states if not agent.knows(x)]
        with self._cond:
            self._models = models
            self._states = {"total": len(self._all_states), "unknown": unknown}

    # -- progress -------------------------------------------------------------------------------

    def _record_trial(self, trial: Trial) -> bool:
        """Count the problem done; True when the robot converged with it."""
        converged = self._count.trial(trial)
        row = {"problem": trial.problem, "mode": trial.mode, "steps": trial.steps,
               "optimal": trial.optimal, "solved": int(trial.reward > 0)}  # fmt: skip
        quiet = self._replay_quiet()
        with self._cond:
            self._progress = self._count.view()
            self._recent_problems.appendleft(row)
        if not quiet:
            self._publish_models(force=converged)
            now = time.monotonic()
            if converged or now - self._published >= PUBLISH_S:
                self._show_board(force=True)
        return converged

    def _summary_line(self) -> str:
        p = self._progress or {}
        return (f"{p.get('problems', 0)} problems, {p.get('signals_given', 0)} signals, "
                f"convergence {p.get('problems_to_convergence')}")  # fmt: skip

    def summary(self) -> dict[str, Any]:
        """The session's outcome (for the command's closing output)."""
        with self._cond:
            p = dict(self._progress)
            counts = dict(self._counts)
        replay = self.folder.path / "replay.toml"
        return {
            "out": str(self.folder.path),
            "status": self.status,
            "reason": self.reason,
            "progress": p,
            "signals": {**counts, "given": counts["nod"] + counts["shake"]},
            "replay": f"sgxcs run {replay} --seed {self.seed}" if p.get("problems") else None,
        }


__all__ = [
    "MessageError",
    "ReplayError",
    "Session",
    "SessionEnded",
    "SessionFolder",
    "check_delay",
    "check_session",
    "replay_config",
]
