"""Table 2 of a reproduction: the Social Model of one SGXCS run, and its check against the
paper's reading.

Table 2 is the Social Model of one SGXCS run (the first model with the paper's simulated teacher
and an XCS social model, its first completed seed): its macro-classifiers, most numerous first,
in the paper's layout, followed by an automatic check against the paper's reading of Table 2:
for every teaching signal (nod or shake, pointing at any button), the fittest matching rule of
*press* predicts +1000 (nod) or -1000 (shake), that of each *gaze* action predicts 0, all within
ε0 and with an error below ε0; and the most numerous rule of each kind ignores the pointing bits
(all '#').
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from envs.encoding import HEAD_BITS, encode_signal, n_buttons_of_signal
from envs.signals import NOD as NOD_NAME
from envs.signals import SHAKE as SHAKE_NAME
from envs.signals import Signal
from experiments.paper.results import Model, models_of, run_dir
from experiments.run.execute import completed
from sgxcs.xcs import XCS, Rule, format_rules

TABLE2 = "table2.txt"
PRESS = 0
#: The head-movement bits of a signal (envs.encoding's layout: nod 10, shake 01).
NOD, SHAKE = HEAD_BITS[NOD_NAME], HEAD_BITS[SHAKE_NAME]
HEAD = len(NOD)


def _matches(condition: str, bits: Sequence[int]) -> bool:
    return all(c == "#" or int(c) == b for c, b in zip(condition, bits))


def _fittest(rules: Sequence[Rule], bits: Sequence[int], action: int) -> Rule | None:
    best = None
    for r in rules:
        if r.action == action and _matches(r.condition, bits):
            if best is None or r.fitness > best.fitness:
                best = r
    return best


def _head_only(condition: str, head: tuple[int, int]) -> bool:
    """The condition matches this head movement and not the other one."""
    other = SHAKE if head == NOD else NOD
    return _matches(condition[:HEAD], head) and not _matches(condition[:HEAD], other)


def _action_is(action: int):
    return lambda r: r.action == action


def check_social_rules(rules: Sequence[Rule], n_buttons: int, epsilon0: float) -> dict[str, Any]:
    """Check a social model's rules against the paper's reading of Table 2 (see module doc)."""

    def good(r: Rule | None, expected: float) -> bool:
        return r is not None and abs(r.prediction - expected) < epsilon0 and r.error < epsilon0

    signals = [
        (HEAD_BITS[name], p, encode_signal(Signal(name, p), n_buttons).tolist())
        for name in (NOD_NAME, SHAKE_NAME)
        for p in range(n_buttons)
    ]
    counts = {"press_nod": [0, 0], "press_shake": [0, 0], "gaze": [0, 0]}
    for head, _, bits in signals:
        kind = "press_nod" if head == NOD else "press_shake"
        expected = 1000.0 if head == NOD else -1000.0
        counts[kind][1] += 1
        counts[kind][0] += good(_fittest(rules, bits, PRESS), expected)
        for a in range(1, n_buttons + 1):
            counts["gaze"][1] += 1
            counts["gaze"][0] += good(_fittest(rules, bits, a), 0.0)

    def dominant(pred) -> Rule | None:
        return next((r for r in rules if pred(r)), None)  # rules come most numerous first

    dominants: dict[str, Any] = {}
    kinds = [
        ("press_nod", 1000.0, lambda r: r.action == PRESS and _head_only(r.condition, NOD)),
        ("press_shake", -1000.0, lambda r: r.action == PRESS and _head_only(r.condition, SHAKE)),
    ] + [(f"gaze_{a}", 0.0, _action_is(a)) for a in range(1, n_buttons + 1)]
    for name, expected, pred in kinds:
        r = dominant(pred)
        dominants[name] = {
            "rule": None if r is None else dataclasses.asdict(r),
            "pointing_all_hash": r is not None and set(r.condition[HEAD:]) == {"#"},
            "prediction_ok": good(r, expected),
        }
    predictions_ok = all(ok == n for ok, n in counts.values())
    pointing_ok = all(d["pointing_all_hash"] and d["prediction_ok"] for d in dominants.values())
    return {
        "epsilon0": epsilon0,
        "fittest_rule_predictions": {k: {"ok": v[0], "of": v[1]} for k, v in counts.items()},
        "most_numerous_rules": dominants,
        "predictions_ok": predictions_ok,
        "pointing_ignored": pointing_ok,
        "recovered": predictions_ok and pointing_ok,
    }


def table2_source(root: Path, manifest: dict[str, Any]) -> tuple[Model, int, Path] | None:
    """The SGXCS run whose Social Model Table 2 shows, or None."""
    for m in models_of(manifest):
        teacher = m.config.get("teacher", {}).get("kind", "none")
        social = m.config.get("social", {}).get("model", "xcs")
        if teacher != "paper" or social != "xcs":
            continue
        for seed in manifest["seeds"]:
            d = run_dir(root, m.key, seed)
            if (d / "social_model.json").exists() and completed(d, m.config, seed) is not None:
                return m, seed, d / "social_model.json"
    return None


def table2(root: Path, manifest: dict[str, Any]) -> tuple[str, dict[str, Any] | None]:
    """The text of ``table2.txt`` and the check's result (None when there is no SGXCS run)."""
    source = table2_source(root, manifest)
    if source is None:
        return (
            "Table 2: no completed run of a model with the paper's teacher and an XCS social "
            "model (with a saved social_model.json) in this reproduction.\n",
            None,
        )
    model, seed, path = source
    social = XCS.from_file(path)
    rules = social.rules()
    n_buttons = n_buttons_of_signal(social.n_inputs)
    check = check_social_rules(rules, n_buttons, social.config.epsilon0)
    check.update(
        {"model": model.key, "seed": seed, "macro": social.size(), "micro": social.micro_size()}
    )
    lines = [
        f"Table 2 (reproduced): the Social Model's macro-classifiers of {model.label}, run seed "
        f"{seed} ({social.size()} macro-classifiers, {social.micro_size()} micro-classifiers), "
        "most numerous first.",
        f"The first {HEAD} bits are the head movement (nod {_bits(NOD)}, shake {_bits(SHAKE)}), "
        f"the other {n_buttons} the pointing; action 0 = press, i = gaze at button i.",
        "",
        format_rules(rules).rstrip("\n"),
        "",
        check_text(check),
    ]
    return "\n".join(lines) + "\n", check


def check_text(check: dict[str, Any]) -> str:
    eps = check["epsilon0"]
    f = check["fittest_rule_predictions"]
    yes = {True: "yes", False: "NO"}
    lines = [
        f"Check against the paper's Table 2 (ε0 = {eps:g}):",
        f"- press + nod: the fittest matching rule predicts +1000 (error < ε0) for "
        f"{f['press_nod']['ok']}/{f['press_nod']['of']} signals",
        f"- press + shake: the fittest matching rule predicts -1000 (error < ε0) for "
        f"{f['press_shake']['ok']}/{f['press_shake']['of']} signals",
        f"- gaze: the fittest matching rule predicts 0 (error < ε0) for "
        f"{f['gaze']['ok']}/{f['gaze']['of']} (signal, gaze action) pairs",
    ]
    for name, d in check["most_numerous_rules"].items():
        r = d["rule"]
        if r is None:
            lines.append(f"- most numerous {name} rule: none")
            continue
        lines.append(
            f"- most numerous {name} rule: {r['condition']} {r['action']} "
            f"pred {r['prediction']:.1f} err {r['error']:.2f} num {r['numerosity']}: "
            f"prediction right {yes[d['prediction_ok']]}, pointing bits all '#' "
            f"{yes[d['pointing_all_hash']]}"
        )
    lines.append(
        f"Table 2 recovered: {yes[check['recovered']]} (predictions: "
        f"{yes[check['predictions_ok']]}; pointing ignored by the main rules: "
        f"{yes[check['pointing_ignored']]})"
    )
    return "\n".join(lines)


def _bits(bits: Sequence[int]) -> str:
    return "".join(str(b) for b in bits)
