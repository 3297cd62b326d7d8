"""A sweep spec (TOML) and the grid of cells it expands to.

A spec::

    [sweep]
    name = "engagement_consistency"     # default: the file's stem
    base = "buttons_sgxcs_qvalue"        # a config name or path; or models = ["a", "b"] (an axis)
    seeds = 10                           # seeds 0..9, or a list [0, 3, 7]
    reference = { teacher.engagement = 1, teacher.consistency = 1 }   # default: the first cell
    # or some of the axes only, e.g. reference = { model = "buttons_xcs" }: each cell is then
    # tested against the cell of the reference's values there and its own values on the others

    [fixed]                              # optional: section.key = value for every cell
    run.problems = 20000

    [axes]                               # section.key = [values]; the grid is their product
    teacher.engagement = [1, 0.3, 0.1, 0.03]
    teacher.consistency = [1, 0.9, 0.8]

    [[exclude]]                          # optional: drop every cell matching all these values
    teacher.engagement = 0.03            # (a list matches any of its values)
    teacher.consistency = [0.9, 0.8]

A cell is one point of the grid: its config is the base (or the cell's model) with the fixed
values, the cell's axis values and the command's ``--set`` overrides applied, checked like any
config. Its key (the folder name under ``runs/``) is ``axis=value`` joined by commas.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from experiments.run import config as cfg

SPEC_DIR = Path(__file__).resolve().parents[1] / "sweeps"
MODEL_AXIS = "model"
#: Sections a cell may set even when its model's config lacks them (every run has them).
ALWAYS_SECTIONS = ("run", "env", "task")
_UNSAFE = re.compile(r"[^A-Za-z0-9._=+,-]")
_SWEEP_KEYS = ("name", "base", "models", "seeds", "reference")
#: The most runs (cells x seeds) a sweep expands without ``--max-runs``: 80 times the bundled
#: study (12 cells x 10 seeds), already ~53 CPU-hours at its ~19 s a run (a day on 2 cores),
#: while every cell is expanded and built before the first run starts (~2 ms a cell measured
#: on a busy 2-core machine: ~20 s for 10,000 cells, silent). A grid past it is far likelier a
#: slip (an axis too many) than a plan; ``--max-runs`` lifts it.
MAX_RUNS = 10_000
#: The longest cell key (a folder name): file names are limited to 255 bytes (ext4, xfs, btrfs,
#: tmpfs, APFS), and ``configs/<key>.toml`` written atomically adds up to 19 characters; a longer
#: key keeps its first characters and ends in ``+`` and 12 hex digits of its full text's hash.
KEY_MAX = 200
_HASH_DIGITS = 12


@dataclass(frozen=True)
class Cell:
    """One point of the grid: its folder name, its label in figures, its axis values (in axis
    order) and its resolved config."""

    key: str
    label: str
    values: dict[str, Any]
    config: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        return {"key": self.key, "label": self.label, "values": self.values, "config": self.config}


@dataclass(frozen=True)
class Spec:
    """A parsed spec with its cells (see the module doc)."""

    name: str
    path: str
    base: str | None
    models: list[str] | None
    axes: dict[str, list[Any]]
    fixed: dict[str, Any]
    exclude: list[dict[str, list[Any]]]
    seeds: list[int]
    overrides: list[str]
    cells: list[Cell] = field(default_factory=list)
    #: key of the reference cell, or, when the reference names some axes only, cell key -> the
    #: key of that cell's own reference (the cell sharing its values on the other axes)
    reference: str | dict[str, str] = ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "path": self.path,
            "base": self.base,
            "models": self.models,
            "axes": self.axes,
            "fixed": self.fixed,
            "exclude": self.exclude,
            "seeds": self.seeds,
            "overrides": self.overrides,
            "reference": self.reference,
        }

    def cell(self, key: str) -> Cell:
        return next(c for c in self.cells if c.key == key)

    @property
    def varying(self) -> list[str]:
        """The axes with more than one value."""
        return [a for a, v in self.axes.items() if len(v) > 1]


def resolve_spec_path(name: str | Path) -> Path:
    """A spec path as given, or the name of a bundled spec (``experiments/sweeps/NAME.toml``)."""
    return cfg.bundled_file(name, SPEC_DIR, "sweep spec")


def load_spec(
    name: str | Path,
    seeds: int | None = None,
    overrides: list[str] | None = None,
    max_runs: int = MAX_RUNS,
) -> Spec:
    """Read, check and expand a spec. ``seeds`` (seeds 0..seeds-1) replaces the spec's seeds;
    ``overrides`` (``section.key=value``) apply to every cell after its axis values; a grid of
    more than ``max_runs`` runs is refused before any cell is built."""
    path = resolve_spec_path(name)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{path}: not valid TOML ({e})") from e
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"sweep spec {path}: not a readable TOML file ({e})") from e
    return parse_spec(data, path, seeds, overrides, max_runs)


def parse_spec(
    data: dict[str, Any],
    path: Path | str = "<spec>",
    seeds: int | None = None,
    overrides: list[str] | None = None,
    max_runs: int = MAX_RUNS,
) -> Spec:
    """A Spec from the parsed TOML ``data`` (see :func:`load_spec`)."""
    where = str(path)
    unknown = sorted(set(data) - {"sweep", "fixed", "axes", "exclude"})
    if unknown:
        raise ValueError(
            f"{where}: unknown table(s) {unknown}; expected sweep, fixed, axes, exclude"
        )
    sweep = _table(data.get("sweep", {}), f"{where}: [sweep]")
    bad = sorted(set(sweep) - set(_SWEEP_KEYS))
    if bad:
        raise ValueError(f"{where}: unknown key(s) sweep.{bad}; expected some of {_SWEEP_KEYS}")
    base, models = sweep.get("base"), sweep.get("models")
    if (base is None) == (models is None):
        raise ValueError(
            f"{where}: give sweep.base (one config) or sweep.models (a list), not both"
        )
    if base is not None and not isinstance(base, str):
        raise ValueError(f"{where}: sweep.base={base!r}: expected a config name or path")
    if models is not None:
        if (
            not isinstance(models, list)
            or not models
            or not all(isinstance(m, str) for m in models)
        ):
            raise ValueError(f"{where}: sweep.models={models!r}: expected a list of config names")
        if len(set(models)) != len(models):
            raise ValueError(f"{where}: sweep.models lists a model twice: {models}")
    axes = _axes(
        _flatten(_table(data.get("axes", {}), f"{where}: [axes]"), f"{where}: axes"), where
    )
    if models is not None:
        axes = {MODEL_AXIS: list(models), **axes}
    fixed = _flatten(_table(data.get("fixed", {}), f"{where}: [fixed]"), f"{where}: fixed")
    for key in fixed:
        _check_key(key, f"{where}: fixed")
        if key in axes:
            raise ValueError(f"{where}: fixed.{key} is also an axis; give it in one place")
    exclude = _exclusions(data.get("exclude", []), axes, where)
    seed_list = _seeds(sweep.get("seeds", 10) if seeds is None else seeds, where, seeds is not None)
    overrides = list(overrides or [])
    for o in overrides:
        section, name, _ = cfg.parse_override(o)
        if f"{section}.{name}" in axes:
            raise ValueError(
                f"--set {o!r}: {section}.{name} is an axis of the sweep; change the spec instead"
            )
    check_size(axes, exclude, len(seed_list), max_runs, where)
    spec = Spec(
        name=str(sweep.get("name", Path(where).stem)),
        path=where,
        base=base,
        models=models,
        axes=axes,
        fixed=fixed,
        exclude=exclude,
        seeds=seed_list,
        overrides=overrides,
    )
    cells = expand(spec)
    reference = _reference(sweep.get("reference"), cells, axes, where)
    return Spec(**{**spec.__dict__, "cells": cells, "reference": reference})


# -- the grid ---------------------------------------------------------------------------------


def expand(spec: Spec) -> list[Cell]:
    """Every cell of the grid (axis order, last axis fastest), exclusions left out."""
    names = list(spec.axes)
    cells: list[Cell] = []
    keys: dict[str, dict[str, Any]] = {}
    configs: dict[str, str] = {}  # a config's fingerprint -> the key of the cell that has it
    for combo in itertools.product(*(spec.axes[a] for a in names)):
        values = dict(zip(names, combo))
        if any(_matches(values, ex) for ex in spec.exclude):
            continue
        key = cell_key(values) if values else "all"
        if key in keys:
            raise ValueError(
                f"cells {keys[key]} and {values} would share the folder {key!r}; "
                "give the axis values distinct texts"
            )
        keys[key] = values
        model = values.get(MODEL_AXIS, spec.base)
        config = cell_config(model, values, spec.fixed, spec.overrides, key)
        twin = configs.setdefault(_fingerprint(config), key)
        if twin != key:
            raise ValueError(
                f"{spec.path}: the cells {twin!r} and {key!r} resolve to the same config: "
                "their runs would be the same runs twice (and be tested twice); keep one value"
            )
        cells.append(Cell(key, cell_label(values, names), values, config))
    if not cells:
        raise ValueError(f"{spec.path}: the exclusions leave no cell to run")
    return cells


def cell_config(
    model: str, values: dict[str, Any], fixed: dict[str, Any], overrides: list[str], key: str
) -> dict[str, Any]:
    """The resolved config of one cell: the model's config, the fixed values, the axis values
    (direct values: an axis value keeps its TOML type), then the overrides."""
    config = copy.deepcopy(cfg.load(model))
    settings = {**fixed, **{k: v for k, v in values.items() if k != MODEL_AXIS}}
    for k, v in settings.items():
        section, name = k.split(".", 1)
        _need_section(config, section, model, k)
        config.setdefault(section, {})[name] = v
    for o in overrides:
        _need_section(config, cfg.parse_override(o)[0], model, o)
    config = cfg.resolve(config, overrides)
    config["run"]["name"] = key
    return config


def cell_key(values: dict[str, Any]) -> str:
    """The folder name of a cell: ``axis=value`` joined by commas, unsafe characters as ``_``;
    one longer than ``KEY_MAX`` shortened, the same way every time (see ``KEY_MAX``)."""
    parts = [f"{a}={_text(v if a != MODEL_AXIS else Path(str(v)).stem)}" for a, v in values.items()]
    key = _UNSAFE.sub("_", ",".join(parts))
    if len(key) <= KEY_MAX:
        return key
    digest = hashlib.sha256(",".join(parts).encode()).hexdigest()[:_HASH_DIGITS]
    return f"{key[: KEY_MAX - _HASH_DIGITS - 1]}+{digest}"


def _fingerprint(config: dict[str, Any]) -> str:
    """A cell's resolved config as text, without its run's name and with 1.0 written as 1 (the
    same value to every reader), so that equal configs compare equal."""

    def norm(v: Any) -> Any:
        if isinstance(v, dict):
            return {k: norm(x) for k, x in v.items()}
        if isinstance(v, list):
            return [norm(x) for x in v]
        if isinstance(v, float) and v.is_integer():
            return int(v)
        return v

    run = {k: v for k, v in config.get("run", {}).items() if k != "name"}
    return json.dumps(norm({**config, "run": run}), sort_keys=True, default=repr)


def cell_label(values: dict[str, Any], axes: list[str]) -> str:
    """A short label: ``key=value`` by the axis's last name part (the model's name alone)."""
    short = {a: a.split(".")[-1] for a in axes}
    if len(set(short.values())) != len(short):
        short = {a: a for a in axes}
    parts = []
    for a, v in values.items():
        parts.append(Path(str(v)).stem if a == MODEL_AXIS else f"{short[a]}={_text(v)}")
    return ", ".join(parts) or "all"


def _text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v)


def _matches(values: dict[str, Any], exclusion: dict[str, list[Any]]) -> bool:
    return all(_same_in(values[k], vs) for k, vs in exclusion.items())


def _same_in(v: Any, vs: list[Any]) -> bool:
    return any(type(v) is type(w) and v == w or _num_eq(v, w) for w in vs)


def _num_eq(a: Any, b: Any) -> bool:
    nums = (int, float)
    return (
        isinstance(a, nums)
        and isinstance(b, nums)
        and not isinstance(a, bool)
        and not isinstance(b, bool)
        and a == b
    )


# -- checks -----------------------------------------------------------------------------------


def _table(value: Any, what: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ValueError(f"{what} must be a table")
    return value


def _flatten(table: dict[str, Any], what: str) -> dict[str, Any]:
    """``{"teacher": {"engagement": x}}`` (TOML dotted keys) -> ``{"teacher.engagement": x}``."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        if isinstance(v, dict):
            for k2, v2 in v.items():
                if isinstance(v2, dict):
                    raise ValueError(f"{what}: {k}.{k2} is a table; expected section.key = value")
                out[f"{k}.{k2}"] = v2
        else:
            out[k] = v
    return out


def _check_key(key: str, what: str) -> None:
    parts = key.split(".")
    if len(parts) != 2 or not all(parts):
        raise ValueError(f"{what}: {key!r} is not section.key (e.g. teacher.engagement)")
    if parts[0] not in cfg.SECTIONS:
        raise ValueError(
            f"{what}: {key!r}: unknown section {parts[0]!r}; expected one of {list(cfg.SECTIONS)}"
        )


def _axes(flat: dict[str, Any], where: str) -> dict[str, list[Any]]:
    axes: dict[str, list[Any]] = {}
    for key, values in flat.items():
        if key == MODEL_AXIS:
            raise ValueError(f"{where}: axes.model: give the models as sweep.models")
        _check_key(key, f"{where}: axes")
        if key == "run.name":
            raise ValueError(f"{where}: axes.run.name: the sweep names every run itself")
        if not isinstance(values, list) or not values:
            raise ValueError(f"{where}: axes.{key}={values!r}: expected a non-empty list of values")
        for v in values:
            if not isinstance(v, (str, int, float, bool)):
                raise ValueError(
                    f"{where}: axes.{key}: value {v!r} is not a string, number or bool"
                )
        for i, v in enumerate(values):
            twin = next((w for w in values[:i] if _same_in(v, [w])), _NONE)
            if twin is not _NONE:
                raise ValueError(
                    f"{where}: axes.{key} lists a value twice ({twin!r} and {v!r} in "
                    f"{values}): their cells would be the same runs; keep one"
                )
        axes[key] = values
    return axes


_NONE = object()


def _exclusions(items: Any, axes: dict[str, list[Any]], where: str) -> list[dict[str, list[Any]]]:
    if not isinstance(items, list):
        raise ValueError(f"{where}: exclude must be an array of tables ([[exclude]])")
    out = []
    for i, item in enumerate(items):
        flat = _flatten(_table(item, f"{where}: exclude[{i}]"), f"{where}: exclude[{i}]")
        if not flat:
            raise ValueError(f"{where}: exclude[{i}] is empty: it would exclude every cell")
        ex: dict[str, list[Any]] = {}
        for key, value in flat.items():
            if key not in axes:
                raise ValueError(
                    f"{where}: exclude[{i}]: {key!r} is not an axis; axes: {list(axes)}"
                )
            vs = value if isinstance(value, list) else [value]
            for v in vs:
                if not _same_in(v, axes[key]):
                    raise ValueError(
                        f"{where}: exclude[{i}]: {key}={v!r} is not a value of the axis {axes[key]}"
                    )
            ex[key] = vs
        out.append(ex)
    return out


def check_size(
    axes: dict[str, list[Any]],
    exclude: list[dict[str, list[Any]]],
    seeds: int,
    max_runs: int,
    where: str,
) -> None:
    """Refuse a grid of more than ``max_runs`` runs (cells x seeds), counted from the axes and
    exclusions alone: before any cell is expanded or built, so that a huge grid fails at once."""
    if not isinstance(max_runs, int) or isinstance(max_runs, bool) or max_runs < 1:
        raise ValueError(f"--max-runs {max_runs!r}: expected a positive number of runs")
    upper = math.prod(len(v) for v in axes.values()) * seeds
    if upper <= max_runs:
        return
    cells, exact = grid_size(axes, exclude)
    runs = cells * seeds
    if runs <= max_runs:
        return
    size = f"{cells:,} cells x {seeds} seed{'s' if seeds != 1 else ''} = {runs:,} runs"
    size = size if exact else f"up to {size}"
    raise ValueError(
        f"{where}: the grid is {size}, more than --max-runs {max_runs:,}; shrink the axes or "
        f"the seeds, or give --max-runs {runs} to run it all"
    )


#: Exclusions counted exactly (inclusion-exclusion); with more, the size is the full product.
_EXACT_EXCLUSIONS = 16


def grid_size(axes: dict[str, list[Any]], exclude: list[dict[str, list[Any]]]) -> tuple[int, bool]:
    """The number of cells of the grid without expanding it, and whether it is exact: the
    product of the axes less the excluded cells (each intersection of exclusions is a sub-grid,
    so inclusion-exclusion counts them); past ``_EXACT_EXCLUSIONS`` exclusions, the product."""
    names = list(axes)
    total = math.prod(len(axes[a]) for a in names)
    if len(exclude) > _EXACT_EXCLUSIONS:
        return total, False
    everything = [frozenset(range(len(axes[a]))) for a in names]
    subgrids = [
        [
            frozenset(i for i, v in enumerate(axes[a]) if a not in ex or _same_in(v, ex[a]))
            for a in names
        ]
        for ex in exclude
    ]

    def excluded(start: int, grid: list[frozenset]) -> int:
        count = 0
        for j in range(start, len(subgrids)):
            meet = [g & s for g, s in zip(grid, subgrids[j])]
            if all(meet):
                size = math.prod(len(m) for m in meet)
                count += size - excluded(j + 1, meet)
        return count

    return total - excluded(0, everything), True


def _seeds(value: Any, where: str, from_option: bool) -> list[int]:
    what = "--seeds" if from_option else f"{where}: sweep.seeds"
    if isinstance(value, int) and not isinstance(value, bool):
        if value < 1:
            raise ValueError(f"{what} {value}: expected a positive number of seeds")
        return list(range(value))
    if (
        isinstance(value, list)
        and value
        and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in value)
        and len(set(value)) == len(value)
    ):
        return list(value)
    raise ValueError(
        f"{what}={value!r}: expected a number of seeds or a list of distinct seeds >= 0"
    )


def _need_section(config: dict[str, Any], section: str, model: str, what: str) -> None:
    if section not in config and section not in ALWAYS_SECTIONS:
        raise ValueError(
            f"{what}: the config {model!r} has no [{section}] section, so the value would "
            "change nothing; exclude those cells ([[exclude]] model = ...) or drop it"
        )


def _reference(
    value: Any, cells: list[Cell], axes: dict[str, list[Any]], where: str
) -> str | dict[str, str]:
    if value is None:
        return cells[0].key
    wanted = _flatten(_table(value, f"{where}: sweep.reference"), f"{where}: sweep.reference")
    for key in wanted:
        if key not in axes:
            raise ValueError(
                f"{where}: sweep.reference: {key!r} is not an axis; axes: {list(axes)}"
            )
    found = [c for c in cells if all(_same_in(c.values[k], [v]) for k, v in wanted.items())]
    if len(found) == 1 and len(wanted) == len(axes):
        return found[0].key
    others = [k for k in axes if k not in wanted]

    def rest(c: Cell) -> tuple:
        return tuple(repr(c.values[k]) for k in others)

    by_rest = {rest(c): c.key for c in found}
    if not found or len(by_rest) != len(found):
        raise ValueError(
            f"{where}: sweep.reference {wanted} matches {len(found)} cells; expected one cell, "
            f"or one per value of the other axes {others}"
        )
    missing = [c.key for c in cells if rest(c) not in by_rest]
    if missing:
        raise ValueError(
            f"{where}: sweep.reference {wanted}: no reference cell for {missing[:3]}; every "
            f"combination of {others} needs one"
        )
    return {c.key: by_rest[rest(c)] for c in cells}
