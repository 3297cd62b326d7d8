"""What the neural models share: validated parameter records, seeded MLP construction, bit-vector
checks, and the save / load file layout.

Importing this module imports torch and sets torch to one intra-op thread (networks this small
run several times slower with two threads on a CPU); set ``SGXCS_TORCH_THREADS`` to another
number to override.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from sgxcs.checks import finite, is_real, known_fields  # noqa: F401  (finite: re-exported)
from sgxcs.files import write_atomic

torch.set_num_threads(int(os.environ.get("SGXCS_TORCH_THREADS", "1")))


# -- parameters ---------------------------------------------------------------------------------
def params_from_dict(cls: type, values: Mapping[str, Any], what: str) -> Any:
    """A ``cls`` dataclass from ``values``, refusing unknown keys by name (lists become tuples)."""
    known_fields(cls, values, f"{what} parameter")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    return cls(**values)


def check_int(what: str, value: Any, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ValueError(f"{what}={value!r}: expected an integer >= {low}")


def check_float(what: str, value: Any, low: float, high: float, *, open_low: bool = False) -> None:
    ok = is_real(value)
    if ok:
        ok = (value > low if open_low else value >= low) and value <= high
    if not ok:
        bracket = "(" if open_low else "["
        raise ValueError(f"{what}={value!r}: expected a number in {bracket}{low}, {high}]")


def check_bool(what: str, value: Any) -> None:
    if not isinstance(value, bool):
        raise ValueError(f"{what}={value!r}: expected true or false")


def check_hidden(what: str, value: Any) -> None:
    if not isinstance(value, tuple) or not value:
        raise ValueError(f"{what}={value!r}: expected a non-empty list of layer widths")
    for w in value:
        check_int(f"{what} width", w, 1)


# -- networks -----------------------------------------------------------------------------------
def mlp(n_in: int, hidden: Sequence[int], n_out: int, seed: int) -> nn.Sequential:
    """A ReLU MLP whose initial weights come from ``seed`` alone (the global torch RNG is left
    as it was)."""
    layers: list[nn.Module] = []
    width = n_in
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        layers.append(nn.Linear(width, n_out))
        return nn.Sequential(*layers)


def n_parameters(net: nn.Module) -> int:
    return int(sum(p.numel() for p in net.parameters()))


def child_seeds(seed: int | None, n: int) -> list[int]:
    """``n`` independent 63-bit seeds spawned from ``seed`` (None: fresh entropy)."""
    children = np.random.SeedSequence(seed).spawn(n)
    return [int(c.generate_state(1, dtype=np.uint64)[0]) & ((1 << 63) - 1) for c in children]


def bits(state: Any, n: int, what: str = "state") -> np.ndarray:
    """``state`` as a float32 vector of ``n`` bits, refusing anything else by value."""
    x = np.asarray(state)
    if x.shape != (n,):
        raise ValueError(f"{what} of shape {x.shape}; expected a bit vector of shape ({n},)")
    if x.dtype.kind not in "biuf":
        raise ValueError(f"{what} {state!r} of dtype {x.dtype}; expected bits 0/1")
    if not ((x == 0) | (x == 1)).all():
        raise ValueError(f"{what} {x.tolist()} has values other than 0 and 1")
    return x.astype(np.float32)


def action_index(action: Any, n_actions: int) -> int:
    a = int(action)
    if a != action or not 0 <= a < n_actions:
        raise ValueError(f"action {action!r} out of range; expected 0..{n_actions - 1}")
    return a


# -- numpy generator state (saved with the model) ------------------------------------------------
def rng_state(rng: np.random.Generator) -> dict[str, Any]:
    return rng.bit_generator.state


def set_rng_state(rng: np.random.Generator, state: dict[str, Any]) -> None:
    rng.bit_generator.state = state


# -- files --------------------------------------------------------------------------------------
def save_file(path: str | Path, payload: dict[str, Any]) -> None:
    """``torch.save`` through ``sgxcs.files.write_atomic``: never half-written."""
    write_atomic(path, lambda f: torch.save(payload, f))


def load_file(path: str | Path, fmt: str, version: int, shape: Mapping[str, int]) -> dict:
    """Read a file written by ``save_file``; refuse another format or version, or one saved for
    other input / output sizes (``shape``: key -> this model's value)."""
    try:
        data = torch.load(Path(path), weights_only=True)
    except Exception as e:  # torch raises many kinds on a corrupt file
        raise ValueError(f"{path}: not a readable {fmt} file ({e})") from e
    if not isinstance(data, dict) or data.get("format") != fmt:
        raise ValueError(f"{path}: not a {fmt} file")
    if data.get("format_version") != version:
        raise ValueError(
            f"{path}: format_version {data.get('format_version')!r}; expected {version}"
        )
    for key, mine in shape.items():
        if data.get(key) != mine:
            raise ValueError(
                f"{path}: saved for {key}={data.get(key)!r}, this model has {key}={mine}; "
                "a model loads only a file of its own shape"
            )
    return data


def load_state(module: Any, state: Any, path: str | Path, what: str) -> None:
    """``module.load_state_dict(state)`` with a clear error on mismatched tensors."""
    try:
        module.load_state_dict(state)
    except (RuntimeError, KeyError, ValueError, TypeError) as e:
        raise ValueError(f"{path}: the saved {what} does not fit this model ({e})") from e
