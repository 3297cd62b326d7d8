"""The parameters section of a reproduction's report: Table 1 of the paper beside the values each
XCS of the reproduction used. The paper's values are read from the ``najar2015`` preset
(``sgxcs.config.PRESETS``, Table 1) and the step limit from the button task's registration
(``envs.BUTTON_STEPS``); only the names and notations are written here."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from experiments.paper.results import Model
from sgxcs.config import XCSConfig

#: The preset that holds Table 1's values.
TABLE1_PRESET = "najar2015"
#: Table 1's rows, in the paper's order: (parameter, notation, XCSConfig field or None for the
#: step limit, which is the env's).
TABLE1 = (
    ("Population size", "N", "N"),
    ("Learning rate", "β", "beta"),
    ("Discount factor", "γ", "gamma"),
    ("GA threshold", "θ_GA", "theta_ga"),
    ("Crossover probability", "χ", "chi"),
    ("Mutation probability", "μ", "mu"),
    ("Accuracy criterion", "ε0", "epsilon0"),
    ("Accuracy falloff rate", "α", "alpha"),
    ("Accuracy exponent", "ν", "nu"),
    ("Prediction initial", "p^0", "p_init"),
    ("Error initial", "ε^0", "epsilon_init"),
    ("Fitness initial", "f^0", "f_init"),
    ("Deletion threshold", "θ_Del", "theta_del"),
    ("GA subsumption threshold", "θ_GAsub", "theta_sub"),
    ("Hash probability", "P#", "p_hash"),
    ("Maximum steps", "N_s", None),
)


def paper_values() -> list[str]:
    """Table 1's values, in TABLE1's order, from the preset and the env registration."""
    from envs import BUTTON_STEPS

    paper = XCSConfig.preset(TABLE1_PRESET)
    return [f"{getattr(paper, f):g}" if f else str(BUTTON_STEPS) for _, _, f in TABLE1]


def xcs_params(section: dict[str, Any]) -> XCSConfig | None:
    params = dict(section)
    if params.pop("model", "xcs") != "xcs":
        return None
    base = XCSConfig.preset(params.pop("preset", "butz_wilson"))
    return XCSConfig.from_dict(params, base=base)


def max_steps(config: dict[str, Any]) -> int | None:
    """The registered step limit of the config's env (looked up in the registry only)."""
    try:
        from experiments.run.build import env_spec

        return env_spec(config["run"]["env"]).max_episode_steps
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
    for (name, notation, field), paper in zip(TABLE1, paper_values()):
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
