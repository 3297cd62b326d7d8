"""Where social guidance pays: problems to convergence against the number of buttons, for XCS,
the paper's SGXCS, the readings of line 11, the Q-table and the neural models.

    python benchmarks/guidance_map.py                       # n_buttons 5 7 10, 10 runs each
    python benchmarks/guidance_map.py --sizes 5 7 --runs 5 --out results/map --jobs 2

Each size is one ``sgxcs compare`` of the models (``--set env.n_buttons=N``) into
``OUT/nN`` (resumable: a rerun computes only the runs that are missing), so every run is an
ordinary run with its trials.csv. A size may need more than the paper's settings
(``SIZE_SETTINGS``: at 10 buttons, 40000 problems per run and N = 4000 for every XCS Task
Model); its models then run as ``SPEC:task.N=4000``, which names their run folders.
Then the map: ``OUT/map.md`` (per model and size: converged
runs, median and quartiles of problems to convergence, signals given until convergence, and the
two-sided Mann-Whitney U test and A12 against XCS of the same size, Holm-corrected across the
whole map), ``OUT/map.json`` (the same rows with every run's figure) and ``OUT/map.png``
(medians with their quartiles against n_buttons; a run that never converged counts as its
problems + 1, on the dashed line of its size).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from experiments.analysis import stats
from experiments.paper.reproduce import reproduce
from experiments.paper.results import resolve_models, run_dir, split_spec
from experiments.run.trials import read_trials
from sgxcs.files import write_text_atomic

MODELS = (
    "xcs",  # the reference: the Task Model alone
    "sgxcs",  # the paper's literal reading of line 11
    # the best reading found (README, "Social guidance"; = configs/buttons_sgxcs_terminal.toml)
    "sgxcs:agent.bootstrap_actions=terminal",
    "buttons_sgxcs_qvalue",  # the paper's future work: a social model of state-action values
    "buttons_qtable",
    "buttons_qtable_sgxcs_terminal",
    "buttons_dqn",
    "buttons_dqn_mlp_qvalue",
)


#: What a size needs beyond ``env.n_buttons``: problems per run and the population size N of
#: every model whose Task Model is an XCS. At 10 buttons Table 1's N = 2000 does not fit XCS
#: (seed 0: 1824 macro-classifiers for 2000 micro-classifiers, nothing generalizes, never
#: converges in 40000 problems), nor do 20000 problems fit the Q-table or the guided models
#: (seed 0: the Q-table converges at 4966, SGXCS-terminal with N = 4000 at 5250).
SIZE_SETTINGS: dict[int, dict[str, int]] = {10: {"problems": 40000, "xcs_N": 4000}}
DEFAULT_PROBLEMS = 20000


def problems_at(n: int, problems: int | None = None) -> int:
    """Problems per run at ``n`` buttons: ``problems`` when given, else the size's setting."""
    if problems is not None:
        return problems
    return SIZE_SETTINGS.get(n, {}).get("problems", DEFAULT_PROBLEMS)


def sized_specs(models: list[str], n: int, window: int = 500) -> list[tuple[str, str]]:
    """(spec as listed, spec as run at ``n`` buttons): the size's XCS N appended to the own
    overrides of every model whose Task Model is an XCS."""
    n_xcs = SIZE_SETTINGS.get(n, {}).get("xcs_N")
    out = []
    for spec in models:
        sized = spec
        if n_xcs is not None:
            (m,) = resolve_models([spec], problems_at(n), window)
            if m.config["task"].get("model") == "xcs":
                _, own = split_spec(spec)
                sized = f"{spec}{',' if own else ':'}task.N={n_xcs}"
        out.append((spec, sized))
    return out


#: Names in the table and the figure (by run key; others keep their compare label).
LABELS = {
    "buttons_xcs": "XCS",
    "buttons_sgxcs": "SGXCS (paper, literal)",
    "buttons_sgxcs+agent.bootstrap_actions=terminal": "SGXCS-terminal",
    "buttons_sgxcs_qvalue": "SGXCS qvalue",
    "buttons_qtable": "Q-table",
    "buttons_qtable_sgxcs_terminal": "Q-table + social XCS (terminal)",
    "buttons_dqn": "DQN",
    "buttons_dqn_mlp_qvalue": "DQN + social MLP (qvalue)",
}


def signals_until(path: Path, problem: int | None) -> int | None:
    """Signals the teacher gave until ``problem`` (the convergence problem), from trials.csv."""
    if problem is None:
        return None
    rows = read_trials(path)
    return int(rows[min(problem, len(rows)) - 1]["signals"]) if rows else None


def collect(out: Path, sizes: list[int], models: list[str], runs: int,
            problems: int | None = None) -> list:  # fmt: skip
    """One row per (model, size) from the compare folders."""
    rows = []
    for n in sizes:
        root = out / f"n{n}"
        pairs = sized_specs(models, n)
        listed = resolve_models([p[0] for p in pairs], problems_at(n, problems), 500)
        resolved = resolve_models([p[1] for p in pairs], problems_at(n, problems), 500,
                                  [f"env.n_buttons={n}"])  # fmt: skip
        for base, m in zip(listed, resolved):
            conv, signals = [], []
            missing = [s for s in range(runs) if not (run_dir(root, m.key, s) / "summary.json")
                       .exists()]  # fmt: skip
            if missing:  # not (yet) run at this size: left out of the map, and said so
                print(f"{m.key} at {n} buttons: runs {missing} missing, left out of the map")
                continue
            for seed in range(runs):
                d = run_dir(root, m.key, seed)
                summary = json.loads((d / "summary.json").read_text())
                c = summary["headline"]["problems_to_convergence"]
                conv.append(c)
                signals.append(signals_until(d / "trials.csv", c))
            label = LABELS.get(base.key, base.label)
            rows.append({"model": label, "key": base.key, "run_key": m.key, "n_buttons": n,
                         "problems": problems_at(n, problems), "conv": conv,
                         "signals": signals})  # fmt: skip
    ref = {r["n_buttons"]: r for r in rows if r["key"] == "buttons_xcs"}
    for r in rows:
        if r["n_buttons"] not in ref:
            raise ValueError(f"no XCS runs at {r['n_buttons']} buttons: the map's reference")
        x = stats.horizon_values(r["conv"], r["problems"])
        y = stats.horizon_values(ref[r["n_buttons"]]["conv"], r["problems"])
        if r["key"] != "buttons_xcs":
            r["p"] = stats.mann_whitney(x, y)["p"]
            r["a12"] = stats.a12(x, y)
    holm = stats.holm([r.get("p") for r in rows])
    for r, p in zip(rows, holm):
        r["p_holm"] = p
    return rows


def table(rows: list) -> str:
    out = ["| model | buttons | converged | median | quartiles | signals to conv. (median) | "
           "A12 vs XCS | p vs XCS (Holm) |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        s = stats.convergence_stats(r["conv"])
        q = [stats.quantile(r["conv"], f) for f in (0.25, 0.75)]
        sig = [v for v in r["signals"] if v is not None]

        def fmt(v):
            return "never" if v is None else f"{v:g}"

        a12 = f"{r['a12']:.2f}" if "a12" in r else "ref."
        p = f"{r['p_holm']:.2g}" if r.get("p_holm") is not None else "ref."
        out.append(
            f"| {r['model']} | {r['n_buttons']} | {s['converged']}/{len(r['conv'])} | "
            f"{fmt(s['median'])} | {fmt(q[0])}-{fmt(q[1])} | "
            f"{fmt(float(np.median(sig))) if sig else '-'} | {a12} | {p} |"
        )
    out.append("")
    horizons = dict(sorted({(r["n_buttons"], r["problems"]) for r in rows}))
    at = ", ".join(f"{p} at {n} buttons" for n, p in horizons.items())
    out.append(f"Runs of {at}; a run that never converged counts as its problems + 1 in the "
               "tests and quartiles.")  # fmt: skip
    return "\n".join(out) + "\n"


def figure(rows: list, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from experiments.paper.figures import save_png

    fig, ax = plt.subplots(figsize=(10, 5))
    labels = list(dict.fromkeys(r["model"] for r in rows))
    for k, label in enumerate(labels):
        mine = sorted((r for r in rows if r["model"] == label), key=lambda r: r["n_buttons"])
        xs = np.array([r["n_buttons"] for r in mine]) + (k - len(labels) / 2) * 0.06
        vals = [stats.horizon_values(r["conv"], r["problems"]) for r in mine]
        med = [np.median(v) for v in vals]
        lo = [np.percentile(v, 25) for v in vals]
        hi = [np.percentile(v, 75) for v in vals]
        ax.errorbar(xs, med, yerr=[np.subtract(med, lo), np.subtract(hi, med)], marker="o",
                    capsize=3, label=label)  # fmt: skip
    for n, problems in sorted({(r["n_buttons"], r["problems"]) for r in rows}):
        ax.hlines(problems, n - 0.4, n + 0.4, color="grey", lw=0.8, ls="--")
        ax.text(n + 0.4, problems, "never converged", va="bottom", ha="right", fontsize=7,
                color="grey")  # fmt: skip
    runs = len(rows[0]["conv"])
    ax.set(xlabel="buttons (n_buttons)", ylabel="problems to convergence (median, quartiles)",
           yscale="log", title=f"Where social guidance pays ({runs} runs per point)")  # fmt: skip
    ax.set_xticks(sorted({r["n_buttons"] for r in rows}))
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[5, 7, 10])
    ap.add_argument("--models", nargs="+", default=list(MODELS))
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--problems", type=int, default=None,
                    help=f"problems per run at every size (default: {DEFAULT_PROBLEMS}, or the "
                    "size's SIZE_SETTINGS)")  # fmt: skip
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("--out", default="results/map")
    ap.add_argument("--only-collect", action="store_true", help="no runs: tables from the folders")
    args = ap.parse_args()
    out = Path(args.out)
    if not args.only_collect:
        for n in args.sizes:
            specs = [sized for _, sized in sized_specs(args.models, n)]
            reproduce(out / f"n{n}", specs, args.runs, problems_at(n, args.problems), 500, 500,
                      args.jobs, [f"env.n_buttons={n}"], progress=False)  # fmt: skip
    rows = collect(out, args.sizes, args.models, args.runs, args.problems)
    if not rows:
        raise SystemExit(f"no complete model at any of the sizes {args.sizes} in {out}")
    write_text_atomic(out / "map.md", table(rows))
    write_text_atomic(out / "map.json", json.dumps(rows, indent=1))
    figure(rows, out / "map.png")
    print((out / "map.md").read_text())


if __name__ == "__main__":
    main()
