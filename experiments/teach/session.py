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
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym

from envs.recording import SignalRecord
from envs.signals import NOD, SHAKE, Signal
from experiments.run.build import Run, build, make_env
from experiments.run.loop import iterate
from experiments.run.metrics import convergence_problem
from experiments.run.trials import Trial
from experiments.teach.folder import SIGNALS, TRIALS, SessionFolder, replay_config, trial_line
from experiments.teach.messages import Exchange, MessageError, SessionEnded, check_delay
from experiments.teach.teacher import PersonTeacher, ReplayError
from experiments.teach.view import action_text, contingency_table, social_rules
from sgxcs.xcs import warm_up

log = logging.getLogger("sgxcs.teach")

RECENT_PROBLEMS = 60
RECENT_SIGNALS = 12


def check_session(config: dict[str, Any], seed: int) -> int:
    """The button count of ``config``'s task, once the session's run is built from ``config``
    and ``seed`` as the session builds it (``experiments.run.build.build``); ValueError for a
    config the page cannot teach (it needs the button task and a social model) or one that
    does not build, naming the value at fault."""
    env_id = config["run"]["env"]
    probe = make_env(env_id, dict(config.get("env", {})))  # the id resolved, nothing imported
    try:
        if not hasattr(probe.unwrapped, "button_of"):
            raise ValueError(
                f"sgxcs teach needs the button task (sgxcs/ButtonPress-v0); the config's run.env "
                f"is {env_id!r}"
            )
    finally:
        probe.close()
    if "social" not in config:
        raise ValueError("sgxcs teach needs a config with a [social] model section")
    try:
        run = build(live_config(config), seed)
    except (TypeError, KeyError, AttributeError) as e:  # a value of a type nothing expects
        raise ValueError(f"the config does not build ({type(e).__name__}: {e})") from None
    try:
        return int(run.env.unwrapped.n_buttons)
    finally:
        run.env.close()


def live_config(config: dict[str, Any]) -> dict[str, Any]:
    """``config`` with the teacher replaced by one that builds the signal machinery and never
    speaks: the session puts the person in its place."""
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in config.items()}
    out["teacher"] = {"kind": "silent"}
    return out


class _Watched(gym.Wrapper):
    """Tells the session of every reset and step of the env (what the robot just did)."""

    def __init__(self, env: gym.Env, session: Session) -> None:
        super().__init__(env)
        self.session = session

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.session._on_reset(obs)
        return obs, info

    def step(self, action):
        self.session._before_step(int(action))
        out = self.env.step(action)
        self.session._after_step(int(action), out)
        return out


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
        clock: Callable[[], float] = time.time,
    ) -> None:
        self.folder = folder
        self.config = folder.config
        self.seed = folder.seed
        self.n_buttons = check_session(self.config, self.seed)
        self.exchange = Exchange(self.n_buttons, delay=delay,
                                 advance_on_signal=advance_on_signal, clock=clock)  # fmt: skip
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
        self._counts = {"asked": 0, "nod": 0, "shake": 0, "none": 0}
        # the agent's thread only
        self.run: Run | None = None
        self.teacher: PersonTeacher | None = None
        self._problem = -1
        self._step = 0
        self._last: dict[str, Any] | None = None
        self._trials: list[dict[str, Any]] = []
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
            self._run()
            reason = "all the config's problems are done"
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

    def _run(self) -> None:
        folder = self.folder
        run = build(live_config(self.config), self.seed)
        warm_up()
        self.teacher = PersonTeacher(folder.records, folder.path, self._go_live, self._ask)
        run.teacher = self.teacher
        run.env = _Watched(run.env, self)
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
            else:
                folder.append_trial(trial)
            self._record_trial(trial)
            if not self.teacher.replaying and i + 1 >= len(recorded):
                self._go_live(self.teacher.calls)
                folder.save(run, self._progress)
            if self.exchange.ended:
                raise SessionEnded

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
        if self._live and self.run is not None and self._trials:
            try:
                self.folder.save(self.run, self._progress)
            except Exception:  # the per-problem save already holds the last good state
                log.exception("could not save at the end")
        with self._cond:
            self.status, self.reason = status, reason
            self.exchange.close()
        log.info("session %s: %s (%s)", status, reason, self._summary_line())
        self.folder.close()

    def _set_status(self, status: str, reason: str = "") -> None:
        with self._cond:
            self.status, self.reason = status, reason
            self.exchange.changed()

    # -- the agent's thread: the teacher's wait -------------------------------------------------

    def _ask(self, call: int, state: tuple[int, ...]) -> SignalRecord:
        """Show ``state`` and wait for the person's signal (the live teacher's answer): its
        record, the action still unknown (-1)."""
        self._publish_models()
        self._show_board()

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
        if not self._replay_quiet():
            self._show_board()

    def _show_board(self) -> None:
        """The table as the person sees it now: buttons, target, gaze, what the robot did."""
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
            self.folder.append_signal(r)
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

    def _publish_models(self) -> None:
        agent = self.run.agent
        models = {"rules": social_rules(agent.social_model, self.n_buttons),
                  "contingency": contingency_table(agent.contingency, self.n_buttons)}  # fmt: skip
        with self._cond:
            self._models = models

    # -- progress -------------------------------------------------------------------------------

    def _record_trial(self, trial: Trial) -> None:
        row = {"problem": trial.problem, "mode": trial.mode, "steps": trial.steps,
               "optimal": trial.optimal, "solved": int(trial.reward > 0)}  # fmt: skip
        self._trials.append(row)
        window = int(self.config["run"]["window"])
        tests = [t for t in self._trials if t["mode"] == "exploit"]
        streak = 0
        for t in reversed(tests):
            if not t["optimal"]:
                break
            streak += 1
        learning = [t for t in self._trials if t["mode"] == "explore"]
        progress = {
            "problems": len(self._trials),
            "learning": len(learning),
            "learning_solved": sum(t["solved"] for t in learning),
            "tests": len(tests),
            "tests_solved": sum(t["solved"] for t in tests),
            "tests_optimal": sum(t["optimal"] for t in tests),
            "optimal_streak": streak,
            "window": window,
            "problems_to_convergence": convergence_problem(self._trials, window),
            "signals_given": trial.signals,
            "macro": trial.macro,
        }
        with self._cond:
            self._progress = progress
            self._recent_problems.appendleft(row)
            if not self._replay_quiet():
                self.exchange.changed()
        if not self._replay_quiet():
            self._publish_models()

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
