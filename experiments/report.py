"""Table 2 and ``report.md`` of a reproduction, generated from the saved results.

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
import shlex
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sgxcs.config import XCSConfig
from sgxcs.xcs import XCS, Rule, format_rules

from .figures import CURVES, FIG2
from .results import PAPER_MODELS, Model, models_of, run_dir
from .runner import completed

TABLE2 = "table2.txt"
REPORT = "report.md"
PRESS = 0
NOD, SHAKE = (1, 0), (0, 1)

#: Table 1 of the paper: (parameter, notation, value, XCSConfig field or None).
TABLE1 = (
    ("Population size", "N", "2000", "N"),
    ("Learning rate", "β", "0.2", "beta"),
    ("Discount factor", "γ", "0.7", "gamma"),
    ("GA threshold", "θ_GA", "25", "theta_ga"),
    ("Crossover probability", "χ", "0.8", "chi"),
    ("Mutation probability", "μ", "0.04", "mu"),
    ("Accuracy criterion", "ε0", "1", "epsilon0"),
    ("Accuracy falloff rate", "α", "0.1", "alpha"),
    ("Accuracy exponent", "ν", "5", "nu"),
    ("Prediction initial", "p^0", "10", "p_init"),
    ("Error initial", "ε^0", "0", "epsilon_init"),
    ("Fitness initial", "f^0", "0.01", "f_init"),
    ("Deletion threshold", "θ_Del", "20", "theta_del"),
    ("GA subsumption threshold", "θ_GAsub", "20", "theta_sub"),
    ("Hash probability", "P#", "0.3", "p_hash"),
    ("Maximum steps", "N_s", "10", None),
)


# -- Table 2 ----------------------------------------------------------------------------------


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
    return _matches(condition[:2], head) and not _matches(condition[:2], other)


def _action_is(action: int):
    return lambda r: r.action == action


def check_social_rules(rules: Sequence[Rule], n_buttons: int, epsilon0: float) -> dict[str, Any]:
    """Check a social model's rules against the paper's reading of Table 2 (see module doc)."""

    def good(r: Rule | None, expected: float) -> bool:
        return r is not None and abs(r.prediction - expected) < epsilon0 and r.error < epsilon0

    signals = [
        (head, p, list(head) + [int(i == p) for i in range(n_buttons)])
        for head in (NOD, SHAKE)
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
            "pointing_all_hash": r is not None and set(r.condition[2:]) == {"#"},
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
    n_buttons = social.n_inputs - 2
    check = check_social_rules(rules, n_buttons, social.config.epsilon0)
    check.update(
        {"model": model.key, "seed": seed, "macro": social.size(), "micro": social.micro_size()}
    )
    lines = [
        f"Table 2 (reproduced): the Social Model's macro-classifiers of {model.label}, run seed "
        f"{seed} ({social.size()} macro-classifiers, {social.micro_size()} micro-classifiers), "
        "most numerous first.",
        "The first two bits are the head movement (nod 10, shake 01), the other "
        f"{n_buttons} the pointing; action 0 = press, i = gaze at button i.",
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


# -- report.md --------------------------------------------------------------------------------


def _fmt(x: Any) -> str:
    """A number for a table: integers as such, else 4 significant digits (1 decimal from 1000)."""
    if x is None:
        return "—"
    if isinstance(x, float):
        if x.is_integer():
            return str(int(x))
        return f"{x:.1f}" if abs(x) >= 1000 else f"{x:.4g}"
    return str(x)


def _p(p: float | None) -> str:
    return "—" if p is None else f"{p:.2g}"


def _conv(x: int | float | None, problems: int) -> str:
    if x is None:
        return f"never (> {problems})"
    return str(int(x)) if float(x).is_integer() else f"{x:.1f}"


def xcs_params(section: dict[str, Any]) -> XCSConfig | None:
    params = dict(section)
    if params.pop("model", "xcs") != "xcs":
        return None
    base = XCSConfig.preset(params.pop("preset", "butz_wilson"))
    return XCSConfig.from_dict(params, base=base)


def max_steps(config: dict[str, Any]) -> int | None:
    try:
        import gymnasium

        import envs  # noqa: F401  (registers the sgxcs/ environments)

        return gymnasium.spec(config["run"]["env"]).max_episode_steps
    except Exception:  # noqa: BLE001 - a missing spec only leaves the cell empty
        return None


def parameters_section(models: Sequence[Model]) -> list[str]:
    columns: list[tuple[list[str], XCSConfig]] = []
    for m in models:
        for part in ("task", "social"):
            if part not in m.config or (part == "social" and "teacher" not in m.config):
                continue
            c = xcs_params(m.config[part])
            if c is None:
                continue
            for names, other in columns:
                if other == c:
                    names.append(f"{m.label} {part}")
                    break
            else:
                columns.append(([f"{m.label} {part}"], c))
    steps = {max_steps(m.config) for m in models}
    lines = ["## Parameters (Table 1)", ""]
    if not columns:
        return lines + ["No XCS model in this reproduction.", ""]
    head = ["Parameter", "Notation", "Paper"] + [f"Used: {', '.join(n)}" for n, _ in columns]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    for name, notation, paper, field in TABLE1:
        if field is None:
            used = [", ".join(str(s) for s in sorted(steps, key=str))] * len(columns)
        else:
            used = [f"{getattr(c, field):g}" for _, c in columns]
        lines.append("| " + " | ".join([name, notation, paper] + used) + " |")
    listed = {f for *_, f in TABLE1 if f}
    rest = [
        f.name for f in dataclasses.fields(XCSConfig) if f.name not in listed and f.name != "name"
    ]
    lines += ["", "Parameters Table 1 does not list (as used):", ""]
    for names, c in columns:
        values = ", ".join(f"{k}={getattr(c, k)}" for k in rest)
        lines.append(f"- {', '.join(names)}: {values}")
    lines.append("")
    return lines


def _settings(models: Sequence[Model]) -> list[str]:
    lines = ["| Model | Given as | Teacher | Social model | Contingency | Agent options |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for m in models:
        c = m.config
        teacher = c.get("teacher", {})
        kind = teacher.get("kind", "none")
        extra = {k: v for k, v in teacher.items() if k != "kind"}
        t = kind + (f" {extra}" if extra else "")
        social = c.get("social", {}).get("model", "—") if kind != "none" else "—"
        cont = c.get("contingency", {}).get("model", "counts") if kind != "none" else "—"
        agent = ", ".join(f"{k}={v}" for k, v in c.get("agent", {}).items()) or "defaults"
        if kind == "none":
            agent = "— (no social model)"
        lines.append(f"| {m.label} (`{m.key}`) | `{m.spec}` | {t} | {social} | {cont} | {agent} |")
    return lines


def command_line(manifest: dict[str, Any], root: Path) -> str:
    args = ["sgxcs", "reproduce", "--models", *[m["spec"] for m in manifest["models"]]]
    args += ["--runs", str(len(manifest["seeds"])), "--problems", str(manifest["problems"])]
    args += ["--window", str(manifest["window"]), "--smooth", str(manifest["smooth"])]
    for o in manifest.get("overrides", []):
        args += ["--set", o]
    return shlex.join(args + ["--out", str(root)])


def _claims(
    summary: dict[str, Any], check: dict[str, Any] | None, overrides: Sequence[str]
) -> list[str]:
    """The paper's claims next to what was measured (only for the paper's three models)."""
    ms = summary["models"]
    if not all(k in ms and ms[k]["runs"] for k in PAPER_MODELS):
        return ["The paper's three models are not all in this reproduction: no comparison."]
    xcs, sg, rb = PAPER_MODELS
    L = {k: ms[k]["label"] for k in PAPER_MODELS}
    tests = {(t["a"], t["b"]): t for t in summary["tests"]}

    def test(a: str, b: str) -> tuple[float | None, float]:
        """p and A12(a, b) (the probability that a run of a needs more problems than b's)."""
        if (a, b) in tests:
            return tests[(a, b)]["p"], tests[(a, b)]["a12"]
        t = tests[(b, a)]
        return t["p"], 1.0 - t["a12"]

    def faster(a: str, b: str) -> str:
        p, a12 = test(a, b)
        who = L[a] if a12 < 0.5 else L[b] if a12 > 0.5 else "neither"
        med = f"medians {_conv(ms[a]['median'], summary['problems'])} vs " + _conv(
            ms[b]["median"], summary["problems"]
        )
        return f"p = {_p(p)}; A12({L[a]}, {L[b]}) = {a12:.2f}, faster: {who}; {med}"

    def faster_sig(a: str, b: str, level: float) -> bool | None:
        p, a12 = test(a, b)
        return None if p is None else (p < level and a12 < 0.5)

    def curve(k: str, name: str) -> float | None:
        return ms[k]["curves"].get(name)

    def best(name: str, lower: bool) -> bool | None:
        v = [curve(k, name) for k in (sg, xcs, rb)]
        if None in v:
            return None
        return all((v[0] < x) if lower else (v[0] > x) for x in v[1:])

    def values(name: str) -> str:
        return ", ".join(f"{L[k]} {_fmt(curve(k, name))}" for k in (sg, xcs, rb))

    def verdict(ok: bool | None) -> str:
        return "not measured" if ok is None else ("consistent" if ok else "**not consistent**")

    compact = None
    if curve(sg, "macro_final") is not None:
        compact = bool(
            curve(sg, "macro_final") < curve(xcs, "macro_final")
            and curve(rb, "macro_final") < curve(xcs, "macro_final")
        )
    rows = [
        (f"{L[rb]} converges in fewer problems than {L[xcs]}, significant at 95% (p < 0.05; "
         "the text says only that they differ, Figures 3-5 show RBXCS ahead)",
         faster(rb, xcs), faster_sig(rb, xcs, 0.05)),
        (f"{L[sg]} converges in fewer problems than {L[xcs]}, significant at 99.9% (p < 0.001)",
         faster(sg, xcs), faster_sig(sg, xcs, 0.001)),
        (f"{L[sg]} converges in fewer problems than {L[rb]}, significant at 99.9% (p < 0.001)",
         faster(sg, rb), faster_sig(sg, rb, 0.001)),
        (f"{L[sg]} outperforms {L[xcs]} and {L[rb]} in number of steps (Figure 3; median over "
         "runs of the mean steps over all test problems)",
         values("steps_mean_over_test"), best("steps_mean_over_test", lower=True)),
        (f"{L[sg]} outperforms {L[xcs]} and {L[rb]} in accumulated reward (Figure 4; median "
         "over runs of the mean reward over all test problems)",
         values("reward_mean_over_test"), best("reward_mean_over_test", lower=False)),
        (f"{L[sg]} and {L[rb]} find more compact populations than {L[xcs]} (Figure 5; median "
         "over runs of the final macro-classifiers of the Task Model)",
         values("macro_final"), compact),
        ("The Social Model learns Table 2's rules (press: +1000 on nod, -1000 on shake; gaze: "
         "0; pointing ignored)",
         "see the check under Table 2" if check else "no SGXCS run",
         None if check is None else check["recovered"]),
    ]  # fmt: skip
    lines = ["| Paper's claim | Measured | Verdict |", "|---|---|---|"]
    lines += [f"| {c} | {m} | {verdict(ok)} |" for c, m, ok in rows]
    lines += [
        "",
        '"consistent" only says that the measured numbers satisfy the claim\'s inequality in '
        f"these {summary['runs']} runs; it is not a test of the claim beyond that.",
    ]
    if overrides:
        lines.append(
            f"These models were run with overrides ({', '.join(overrides)}): the paper's claims "
            "are about the models as the paper describes them."
        )
    return lines


def write_report(
    root: Path,
    manifest: dict[str, Any],
    summary: dict[str, Any],
    timing: dict[str, Any] | None,
    table2_text: str,
) -> str:
    """The text of ``report.md`` (the caller writes it)."""
    models = models_of(manifest)
    problems = summary["problems"]
    ms = summary["models"]
    out = ["# Reproduction of Najar, Sigaud & Chetouani (GECCO 2015), section 4", ""]
    out += [
        "Generated by `sgxcs reproduce` / `sgxcs figures` from the runs saved in this folder; "
        "every number below is computed from them.",
        "",
        "Command (equivalent):",
        "",
        "```",
        command_line(manifest, root),
        "```",
        "",
        "## Setup",
        "",
        f"- Runs per model: {summary['runs']}; run k uses seed k (seeds "
        f"{manifest['seeds'][0]}..{manifest['seeds'][-1]}).",
        f"- Problems per run: {problems}, learning (explore) and test (exploit) problems "
        "alternating, learning first; test problems neither learn nor hear the teacher.",
        f"- Convergence: {summary['convergence']}. A run that never converged is reported as "
        f'"never"; for the tests and Figure 2 it counts as converging at {problems + 1}.',
        f"- Figures 3-5: per test problem, a trailing moving average over {summary['smooth']} "
        "test problems per run, then the median (line) and min-max (band) over runs.",
        "- Median / min / max of problems to convergence are order statistics over all runs, a "
        'run that never converged ranking last; "never" where the statistic falls on such a run.',
        "- Effect size: Vargha-Delaney A12(a, b) = P(X_a > X_b) + 0.5 P(X_a = X_b), the "
        "probability that a run of a needs more problems than a run of b (< 0.5: a is faster).",
    ]
    if manifest.get("overrides"):
        out.append(f"- Common overrides: {', '.join(f'`{o}`' for o in manifest['overrides'])} "
                   "(applied to each model whose config has that section).")  # fmt: skip
    if summary["window"] != manifest["window"]:
        out.append(f"- Re-analysed with a convergence window of {summary['window']} (the runs "
                   f"were made with {manifest['window']}).")  # fmt: skip
    missing = {k: v["missing_seeds"] for k, v in ms.items() if v["missing_seeds"]}
    if missing:
        out.append(f"- **Incomplete**: runs missing (not finished yet): {missing}.")
    out += ["", *_settings(models), ""]
    out += parameters_section(models)

    out += ["## Problems to convergence (Figure 2)", ""]
    head = ["Run (seed)"] + [ms[m.key]["label"] for m in models]
    out.append("| " + " | ".join(head) + " |")
    out.append("|" + "---|" * len(head))
    for seed in manifest["seeds"]:
        row = [str(seed)]
        for m in models:
            d = ms[m.key]
            if seed in d["seeds"]:
                row.append(_conv(d["problems_to_convergence"][d["seeds"].index(seed)], problems))
            else:
                row.append("(missing)")
        out.append("| " + " | ".join(row) + " |")
    for stat in ("median", "min", "max"):
        out.append("| **" + stat + "** | " + " | ".join(
            _conv(ms[m.key][stat], problems) if ms[m.key]["runs"] else "—" for m in models
        ) + " |")  # fmt: skip
    out.append("| converged | " + " | ".join(
        f"{ms[m.key]['converged']}/{ms[m.key]['runs']}" for m in models) + " |")  # fmt: skip
    out += ["", f"![Figure 2: problems to convergence]({FIG2})", ""]

    out += ["## Pairwise tests (two-sided Mann-Whitney U, A12)", ""]
    out += ["| a | b | U | p | mark | A12(a, b) | effect | note |", "|---" * 8 + "|"]
    for t in summary["tests"]:
        note = ""
        if ms[t["a"]]["converged"] == 0 and ms[t["b"]]["converged"] == 0:
            note = "neither converged in any run: the test cannot tell them apart"
        out.append(
            f"| {ms[t['a']]['label']} | {ms[t['b']]['label']} | {t['U']:g} | {_p(t['p'])} | "
            f"{t['mark']} | {t['a12']:.3f} | {t['a12_magnitude']} | {note} |"
        )
    if not summary["tests"]:
        out.append("| (one model: no test) | | | | | | | |")
    out.append("")

    out += ["## Steps, reward and population (Figures 3-5)", ""]
    out += ["| Model | mean steps (all tests) | final steps | mean reward (all tests) | "
            "final reward | final population (macro) | teacher signals |",
            "|---|---|---|---|---|---|---|"]  # fmt: skip
    for m in models:
        c = ms[m.key]["curves"]
        out.append(
            f"| {ms[m.key]['label']} | {_fmt(c.get('steps_mean_over_test'))} | "
            f"{_fmt(c.get('steps_final'))} | {_fmt(c.get('reward_mean_over_test'))} | "
            f"{_fmt(c.get('reward_final'))} | {_fmt(c.get('macro_final'))} | "
            f"{_fmt(c.get('signals_total'))} |"
        )
    out += [
        "",
        f'Medians over runs; "final" is the mean of the last {summary["smooth"]} test problems '
        "(the last point of the smoothed curve); teacher signals: signals given over the run.",
        "",
    ]
    for _metric, (name, title, _) in CURVES.items():
        out += [f"![{title}]({name})", ""]

    out += ["## Table 2: the Social Model's rules", ""]
    lines = table2_text.rstrip("\n").split("\n")
    if summary.get("table2"):
        # the rules table is long: show the most numerous, the full table is in table2.txt
        try:
            start = lines.index("Cond\tAct\tPred\tErr\tFit\tExp\tNum")
            end = lines.index("", start)
        except ValueError:
            start = end = 0
        shown = lines[start : min(end, start + 16)]
        out += lines[:start]
        out += ["```", *shown, "```", ""]
        if end - start > len(shown):
            out += [f"({end - start - len(shown)} more rules in [{TABLE2}]({TABLE2}).)", ""]
        out += lines[end + 1 :]
    else:
        out += lines
    out.append("")

    out += ["## The paper's claims and this reproduction", ""]
    out += _claims(summary, summary.get("table2"), manifest.get("overrides", []))
    out.append("")

    out += ["## Time", ""]
    if timing and timing.get("invocations"):
        calls = timing["invocations"]
        out.append(
            f"Wall time of each `sgxcs reproduce` into this folder (same settings), on "
            f"{timing['cpus']} CPUs:"
        )
        out.append("")
        for i, t in enumerate(calls, 1):
            out.append(
                f"{i}. {t['wall_s']:.1f} s ({t['jobs']} parallel jobs; it ran {t['runs_computed']} "
                f"runs and found {t['runs_skipped']} already done; statistics, figures and "
                f"report {t['aggregate_s']:.1f} s; 1-minute load average of the machine "
                f"{t['load_average'][0]:g} at the start, {t['load_average'][1]:g} at the end)"
            )
        ran = [t for t in calls if t["runs_computed"]]
        out.append("")
        if len(ran) == 1 and ran[0]["runs_skipped"] == 0:
            out.append(f"- The whole reproduction took {ran[0]['wall_s']:.1f} s in one call.")
        elif ran:
            out.append(
                f"- The calls that ran runs took {sum(t['wall_s'] for t in ran):.1f} s together "
                "(the reproduction was done in several parts)."
            )
        out.append(
            f"- Sum of the run times of all runs: {timing['run_time_sum_s']:.1f} s "
            f"(slowest run {timing['slowest_run_s']:.1f} s). A load average above the number "
            "of CPUs means other processes shared them: the times are then longer than alone."
        )
    else:
        out.append("- No timing.json: these figures were drawn from runs made elsewhere.")
    out.append("")
    return "\n".join(out)
