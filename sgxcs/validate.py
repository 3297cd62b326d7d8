"""Checks of what an XCS is built or loaded from: sizes, a population size that covering can
live with, and every field of a saved model file, each refused with a message naming it.

A saved file is checked in full before anything of the model it is loaded into changes, so a
refused load leaves the model as it was.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .checks import COUNT_LIMIT, VALUE_LIMIT, bounded_reward, count, integer, shown
from .config import XCSConfig
from .population import DONT_CARE
from .random import state_from_list

FORMAT = "sgxcs.xcs"
#: 2: classifiers carry their uid, and the [A] of the last act / the pending [A]-1 are saved;
#: version 1 files (no uids) still load, their classifiers numbered in file order.
FORMAT_VERSION = 2

#: One saved classifier: condition, action, prediction, error, fitness, action-set size,
#: experience, time stamp, numerosity (``Population.add``'s first nine arguments), and its
#: mutation rate (None in files written before it was saved).
Row = tuple[np.ndarray, int, float, float, float, float, int, int, int, float | None]


def xcs_sizes(n_inputs: Any, n_actions: Any) -> tuple[int, int]:
    """``n_inputs`` and ``n_actions`` as positive ints (``1.7``, ``0``, ``True`` refused)."""
    return integer(n_inputs, "n_inputs", 1), integer(n_actions, "n_actions", 1)


def xcs_config(config: Any, n_actions: int) -> XCSConfig:
    """``config`` (None: the defaults) checked against the action count: N must hold one
    covering classifier per action of a match set (θmna of them), else covering adds one,
    deletion removes one, and the match set never fills: an endless loop in compiled code."""
    if config is None:
        config = XCSConfig()
    if not isinstance(config, XCSConfig):
        raise ValueError(f"config {config!r}: expected an XCSConfig")
    mna = min(config.mna(n_actions), n_actions)
    if config.N < mna:
        raise ValueError(
            f"XCS parameter N={config.N} is invalid: expected N >= {mna}, the number of actions "
            f"covering puts in every match set (theta_mna; {n_actions} actions here), or "
            "covering and deletion never end"
        )
    return config


def read_json(path: str | Path, what: str = "sgxcs XCS file") -> Any:
    """The JSON content of ``path``; an unreadable or corrupt file is refused naming the path."""
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except RecursionError:  # json recurses once per nesting level of [ or {
        raise ValueError(f"{path}: not a readable {what} (nested too deeply)") from None
    except (OSError, UnicodeDecodeError, ValueError) as e:  # ValueError: also a 5000-digit int
        raise ValueError(f"{path}: not a readable {what} ({e})") from e


def xcs_header(data: Any, source: str) -> tuple[int, int, XCSConfig]:
    """The sizes and the parameters a saved XCS file declares, checked."""

    def fail(why: str) -> ValueError:
        return ValueError(f"{source}: {why}")

    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise fail(f"not an sgxcs XCS file (format must be {FORMAT!r})")
    version = data.get("format_version")
    if isinstance(version, bool) or version not in (1, FORMAT_VERSION):
        raise fail(f"format_version {version!r}; expected 1 or {FORMAT_VERSION}")
    try:
        n_inputs, n_actions = xcs_sizes(data.get("n_inputs"), data.get("n_actions"))
        if not isinstance(data.get("config"), dict):
            raise ValueError(f"config {data.get('config')!r}: expected a table of parameters")
        config = xcs_config(XCSConfig.from_dict(data["config"]), n_actions)
    except ValueError as e:
        raise fail(str(e)) from e
    return n_inputs, n_actions, config


def _condition(text: Any, n_inputs: int) -> np.ndarray:
    if not isinstance(text, str) or len(text) != n_inputs or set(text) - set("01#"):
        raise ValueError(f"condition {shown(text)}: expected {n_inputs} symbols of '0', '1', '#'")
    return np.array([DONT_CARE if c == "#" else int(c) for c in text], dtype=np.int8)


def _bits(text: Any, n_inputs: int) -> np.ndarray:
    """A saved state ('0110') as an int8 bit vector; refuses a wrong length or symbol."""
    if not isinstance(text, str) or len(text) != n_inputs or set(text) - set("01"):
        raise ValueError(f"state {shown(text)}: expected {n_inputs} bits '0'/'1'")
    return np.array([int(c) for c in text], dtype=np.int8)


def _number(
    row: dict, key: str, low: float = -VALUE_LIMIT, strict: bool = False,
    high: float = VALUE_LIMIT,
) -> float:  # fmt: skip
    """``row[key]``, a finite number in ``[low, high]`` (``(low, high]`` when ``strict``): the
    upper bound keeps every later sum and square of the model finite."""
    v = row[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ValueError(f"{key} {shown(v)} is invalid: expected a finite number")
    if (v <= low if strict else v < low) or v > high:
        bracket = "(" if strict else "["
        raise ValueError(f"{key} {shown(v)} is invalid: expected a number in {bracket}{low:g}, "
                         f"{high:g}]")  # fmt: skip
    return float(v)


def _int(row: dict, key: str, low: int) -> int:
    v = row[key]
    try:
        return count(v, key, low)
    except ValueError:
        raise ValueError(
            f"{key} {shown(v)} is invalid: expected an integer in {low}..2**53"
        ) from None


def classifier(row: Any, n_inputs: int, n_actions: int, time: int, n: int = COUNT_LIMIT) -> Row:
    """One saved classifier, every field checked: a condition over ``n_inputs`` symbols, an
    action in range, a prediction of magnitude at most VALUE_LIMIT, error in [0, VALUE_LIMIT],
    fitness in [0, n], action-set size in (0, n] (``n``: the population size N), integer
    experience in 0..2**53, time stamp in 0..time, numerosity in 1..n (``2.7`` is refused) and,
    when given, a mutation rate in [0, 1] (None when absent: files before it load with the
    config's μ)."""
    if not isinstance(row, dict):
        raise ValueError(f"{shown(row)}: expected a table of fields")
    try:
        cond = _condition(row["condition"], n_inputs)
        action = _int(row, "action", 0)
        if action >= n_actions:
            raise ValueError(f"action {action} out of range 0..{n_actions - 1}")
        prediction = _number(row, "prediction")
        error = _number(row, "error", 0.0)
        fitness = _number(row, "fitness", 0.0, high=n)
        aset = _number(row, "action_set_size", 0.0, strict=True, high=n)
        experience = _int(row, "experience", 0)
        stamp = _int(row, "time_stamp", 0)
        if stamp > time:
            raise ValueError(f"time_stamp={stamp} is after the model's time {time}")
        numerosity = _int(row, "numerosity", 1)
        if numerosity > n:
            raise ValueError(f"numerosity={numerosity} exceeds N={n}")
        rate = _number(row, "mutation_rate", 0.0) if "mutation_rate" in row else None
        if rate is not None and rate > 1.0:
            raise ValueError(f"mutation_rate={rate!r} is invalid: expected a probability in [0, 1]")
    except KeyError as e:
        raise ValueError(f"missing field {e}") from None
    return cond, action, prediction, error, fitness, aset, experience, stamp, numerosity, rate


def xcs_state(
    data: Any, n_inputs: int, n_actions: int, source: str
) -> tuple[XCSConfig, int, np.ndarray, list[Row], list[int], int]:
    """(parameters, time, random state, classifiers, their uids, the next free uid) of a saved
    XCS file for a model of ``n_inputs`` bits and ``n_actions`` actions; anything invalid is
    refused naming ``source`` and the field: other sizes, a bad header, a bad classifier, two
    classifiers of one condition and action (a macro-classifier stands for all its copies),
    numerosities summing over N, two classifiers of one uid. A file without uids (version 1, or
    written by hand) numbers its classifiers in file order."""

    def fail(why: str) -> ValueError:
        return ValueError(f"{source}: {why}")

    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise fail(f"not an sgxcs XCS file (format must be {FORMAT!r})")
    for key, mine in (("n_inputs", n_inputs), ("n_actions", n_actions)):
        if data.get(key) != mine:
            raise fail(f"{key}={data.get(key)!r} does not match this model's {mine}")
    _, _, config = xcs_header(data, source)
    try:
        time = count(data["time"], "time", 0)
        rng = state_from_list(data["rng"])
        rows = data["classifiers"]
    except KeyError as e:
        raise fail(f"bad header (no {e})") from None
    except ValueError as e:
        raise fail(f"bad header ({e})") from e
    if not isinstance(rows, list):
        raise fail("classifiers must be a list")
    if len(rows) > config.N:
        raise fail(f"{len(rows)} classifiers exceed N={config.N}")
    out: list[Row] = []
    seen: dict[tuple[bytes, int], int] = {}
    micro = 0
    for k, row in enumerate(rows):
        try:
            parsed = classifier(row, n_inputs, n_actions, time, config.N)
        except ValueError as e:
            raise fail(f"classifier {k}: {e}") from e
        key = (parsed[0].tobytes(), parsed[1])
        if key in seen:
            raise fail(
                f"classifiers {seen[key]} and {k} have the same condition {row['condition']} "
                f"and action {parsed[1]}; expected one macro-classifier per condition and action"
            )
        seen[key] = k
        micro += parsed[8]
        out.append(parsed)
    if micro > config.N:
        raise fail(f"numerosities sum to {micro} > N={config.N}")
    uids, next_uid = _uids(data, rows, fail)
    return config, time, rng, out, uids, next_uid


def _uids(data: dict, rows: list, fail) -> tuple[list[int], int]:
    if data["format_version"] == 1 or not all("uid" in r for r in rows):
        return list(range(len(rows))), len(rows)
    uids = []
    for k, r in enumerate(rows):
        try:
            uids.append(count(r["uid"], "uid", 0))
        except ValueError as e:
            raise fail(f"classifier {k}: {e}") from e
    if len(set(uids)) != len(uids):
        raise fail("two classifiers share a uid; expected one uid per macro-classifier")
    next_uid = data.get("next_uid")
    lowest = max(uids) + 1 if uids else 0
    try:
        next_uid = count(next_uid, "next_uid", lowest)
    except ValueError as e:
        raise fail(f"{e} (above every classifier's uid)") from e
    return uids, next_uid


def _uid_list(values: Any, next_uid: int, what: str) -> np.ndarray:
    """A saved action set: a list of distinct uids below ``next_uid`` (ids handed out so far)."""
    if not isinstance(values, list):
        raise ValueError(f"{what} {shown(values)}: expected a list of classifier uids")
    uids = [count(v, f"{what}[{i}]") for i, v in enumerate(values)]
    if any(u >= next_uid for u in uids) or len(set(uids)) != len(uids):
        raise ValueError(
            f"{what} {shown(values)}: expected distinct uids below next_uid={next_uid}"
        )
    return np.array(uids, dtype=np.int64)


def xcs_sets(data: dict, n_inputs: int, n_actions: int, next_uid: int) -> tuple[Any, Any]:
    """The saved [A] of the last act (``chosen``: state, action, uids) and the pending [A]-1
    (``pending``: uids, state, reward, next state, ga), each None when absent; every field
    checked (a reward as ``learn`` would take it, uids handed out already)."""
    c, p = data.get("chosen"), data.get("pending")
    chosen = pending = None
    if c is not None:
        if not isinstance(c, dict):
            raise ValueError(f"chosen {shown(c)}: expected a table (state, action, uids)")
        action = integer(c["action"], "chosen action", 0)
        if action >= n_actions:
            raise ValueError(f"chosen action {action} out of range 0..{n_actions - 1}")
        chosen = (_bits(c["state"], n_inputs), action, _uid_list(c["uids"], next_uid, "uids"))
    if p is not None:
        if not isinstance(p, dict):
            raise ValueError(f"pending {shown(p)}: expected a table (uids, state, reward, ...)")
        if not isinstance(p["ga"], bool):
            raise ValueError(f"ga={shown(p['ga'])}; expected true or false")
        pending = (_uid_list(p["uids"], next_uid, "uids"), _bits(p["state"], n_inputs),
                   bounded_reward(p["reward"], "pending reward"),
                   _bits(p["next_state"], n_inputs), p["ga"])  # fmt: skip
    return chosen, pending
