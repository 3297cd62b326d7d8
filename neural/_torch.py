"""What the neural models share: validated parameter records, seeded MLP construction and its
lean forward pass and gradient-step helpers, bit-vector checks (cached per model), and the save /
load file layout.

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
import torch.nn.functional as F
from torch import nn

from sgxcs.checks import count, finite, is_real, known_fields, shown  # noqa: F401  (finite: re-exported)
from sgxcs.files import write_atomic

torch.set_num_threads(int(os.environ.get("SGXCS_TORCH_THREADS", "1")))


# -- parameters ---------------------------------------------------------------------------------
def params_from_dict(cls: type, values: Mapping[str, Any], what: str) -> Any:
    """A ``cls`` dataclass from ``values``, refusing unknown keys by name (lists become tuples)."""
    if not isinstance(values, Mapping):
        raise ValueError(f"{what} parameters {shown(values)}: expected a table")
    known_fields(cls, values, f"{what} parameter")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    return cls(**values)


#: Largest layer width and replay memory (rows): both are allocated up front, so a larger one
#: is a typo or a hostile file, not a model (10**7 rows of a few floats is already ~1 GB).
MAX_WIDTH, MAX_ROWS = 65_536, 10_000_000


def check_int(what: str, value: Any, low: int, high: int = 2**53) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ValueError(f"{what}={shown(value)}: expected an integer in {low}..{high:,}")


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
        check_int(f"{what} width", w, 1, MAX_WIDTH)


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


# -- the hot path: one step costs torch's per-call overhead on tiny tensors, not arithmetic -----
#: The (weight, bias) of each ``nn.Linear`` of an ``mlp``, in order (a ReLU between two).
Layers = list[tuple[torch.Tensor, torch.Tensor]]


def linear_layers(net: nn.Sequential) -> Layers:
    """The parameters ``forward`` runs ``net`` (an ``mlp``) on; they are ``net``'s own tensors,
    so an optimizer step or a ``load_state_dict`` (which copies in place) is seen."""
    kinds = [type(m) for m in net]
    if kinds[-1] is not nn.Linear or any(
        k is not (nn.Linear if i % 2 == 0 else nn.ReLU) for i, k in enumerate(kinds)
    ):  # fmt: skip
        raise ValueError(f"expected an mlp (Linear, ReLU, ..., Linear); got {kinds}")
    return [(m.weight, m.bias) for m in net if isinstance(m, nn.Linear)]


def forward(layers: Layers, x: torch.Tensor) -> torch.Tensor:
    """``net(x)`` of the ``mlp`` whose ``linear_layers`` these are, without ``nn.Module``'s
    per-call machinery (hooks, a Python frame per layer: two thirds of a one-state forward).
    The same ``F.linear`` and ``torch.relu`` calls as ``nn.Linear`` and ``nn.ReLU`` make, on the
    same tensors in the same order: the same values bit for bit, and the same autograd graph."""
    last = len(layers) - 1
    for i, (w, b) in enumerate(layers):
        x = F.linear(x, w, b)
        if i < last:
            x = torch.relu(x)
    return x


def clear_grads(params: Sequence[torch.Tensor]) -> None:
    """``optimizer.zero_grad(set_to_none=True)`` for an optimizer of exactly ``params`` (all it
    does is this loop, under a profiler record)."""
    for p in params:
        p.grad = None


def clip_grad_norm(params: Sequence[torch.Tensor], max_norm: float) -> None:
    """``torch.nn.utils.clip_grad_norm_(params, max_norm)`` for CPU float32 parameters, as the
    torch 2.13 code does it on them (the foreach path, one device and dtype group: the same
    operations in the same order, without its list copies, regrouping and three no_grad
    wrappers; a test checks the gradients bit for bit against torch's)."""
    grads = [p.grad for p in params if p.grad is not None]
    if not grads:
        return
    max_norm = float(max_norm)
    with torch.no_grad():
        norms = torch._foreach_norm(grads, 2.0)
        total_norm = torch.linalg.vector_norm(torch.stack(norms), 2.0)
        clip_coef = max_norm / (total_norm + 1e-6)
        clip_coef_clamped = torch.clamp(clip_coef, max=1.0)
        torch._foreach_mul_(grads, clip_coef_clamped)


#: The Adam options ``adam_step`` implements: torch's defaults, any learning rate.
PLAIN_ADAM = {"betas": (0.9, 0.999), "eps": 1e-8, "weight_decay": 0, "amsgrad": False,
              "maximize": False, "foreach": None, "capturable": False, "differentiable": False,
              "fused": None, "decoupled_weight_decay": False}  # fmt: skip


def plain_adam(optimizer: torch.optim.Optimizer) -> bool:
    """Is ``optimizer`` a ``torch.optim.Adam`` with the options of ``PLAIN_ADAM`` (any float
    lr)? (Asked before every step: a plain loop, a few microseconds.)"""
    if type(optimizer) is not torch.optim.Adam:
        return False
    for group in optimizer.param_groups:
        if type(group["lr"]) is not float:
            return False
        for key, value in _PLAIN_ITEMS:
            if group.get(key) != value:
                return False
    return True


_PLAIN_ITEMS = tuple(PLAIN_ADAM.items())


def adam_step(optimizer: torch.optim.Adam) -> None:
    """``optimizer.step()`` of a ``plain_adam`` on CPU tensors, in the form of torch 2.13's own
    ``foreach`` Adam: a handful of ``torch._foreach_*`` calls for all the parameters instead of
    nine Python-level operations per parameter (plus the step's hooks, profiler records and
    regrouping). On the CPU a foreach call runs the single-tensor operation on each tensor
    (``lerp_``, ``mul_``, ``addcmul_``, ``sqrt``, ``div_``, ``add_``, ``addcdiv_``) with the same
    scalars, so parameters and moments come out bit for bit those of the default (single-tensor)
    step; the state (``step``, ``exp_avg``, ``exp_avg_sq`` per parameter) is the optimizer's own,
    created as torch creates it, so ``state_dict`` / ``load_state_dict`` are unchanged
    (``tests/test_neural_fast_path.py`` checks both against ``optimizer.step()``)."""
    for group in optimizer.param_groups:
        params = [p for p in group["params"] if p.grad is not None]
        if not params:
            continue
        grads, exp_avgs, exp_avg_sqs, steps = [], [], [], []
        for p in params:
            state = optimizer.state[p]
            if len(state) == 0:  # Adam._init_group's lazy initialization
                state["step"] = torch.tensor(0.0, dtype=_scalar_dtype())
                state["exp_avg"] = torch.zeros_like(p, memory_format=torch.preserve_format)
                state["exp_avg_sq"] = torch.zeros_like(p, memory_format=torch.preserve_format)
            grads.append(p.grad)
            exp_avgs.append(state["exp_avg"])
            exp_avg_sqs.append(state["exp_avg_sq"])
            steps.append(state["step"])
        beta1, beta2 = group["betas"]
        lr, eps = group["lr"], group["eps"]
        with torch.no_grad():
            torch._foreach_add_(steps, torch.tensor(1.0, device="cpu"), alpha=1.0)
            torch._foreach_lerp_(exp_avgs, grads, 1 - beta1)
            torch._foreach_mul_(exp_avg_sqs, beta2)
            torch._foreach_addcmul_(exp_avg_sqs, grads, grads, 1 - beta2)
            counts = [step.item() for step in steps]  # torch reads each twice: the same value
            bias_correction1 = [1 - beta1**step for step in counts]
            bias_correction2 = [1 - beta2**step for step in counts]
            step_size = [(lr / bc) * -1 for bc in bias_correction1]
            bias_correction2_sqrt = [bc**0.5 for bc in bias_correction2]
            exp_avg_sq_sqrt = torch._foreach_sqrt(exp_avg_sqs)
            torch._foreach_div_(exp_avg_sq_sqrt, bias_correction2_sqrt)
            torch._foreach_add_(exp_avg_sq_sqrt, eps)
            torch._foreach_addcdiv_(params, exp_avgs, exp_avg_sq_sqrt, step_size)


def _scalar_dtype() -> torch.dtype:
    """The dtype torch's Adam keeps its step count in (``optimizer._get_scalar_dtype``)."""
    return torch.float64 if torch.get_default_dtype() == torch.float64 else torch.float32


def copy_parameters(dst: Sequence[torch.Tensor], src: Sequence[torch.Tensor]) -> None:
    """``dst_net.load_state_dict(src_net.state_dict())`` for two ``mlp`` of one shape (no
    buffers): the same in-place copies, without building and matching the state dicts."""
    with torch.no_grad():
        for d, s in zip(dst, src, strict=True):
            d.copy_(s)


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


class BitInputs:
    """``bits`` of one model's inputs, remembered by value: a state is checked and converted
    once, and a later call with an equal array (same dtype, shape and bytes) returns the same
    float32 vector and the tensor that shares its memory. The states of a task recur (25 task
    states, a few signals), so a step's input checks and numpy -> torch conversions become one
    dictionary look-up. At most ``limit`` states are remembered (then it starts over)."""

    def __init__(self, n: int, what: str = "state", limit: int = 4096):
        self.n, self.what, self.limit = n, what, limit
        self._known: dict[tuple, tuple[np.ndarray, torch.Tensor]] = {}

    def __call__(self, state: Any) -> tuple[np.ndarray, torch.Tensor]:
        x = state if type(state) is np.ndarray else np.asarray(state)
        key = (x.dtype.str, x.shape, x.tobytes())
        hit = self._known.get(key)
        if hit is None:
            v = bits(state, self.n, self.what)  # refuses anything but n bits, as before
            hit = (v, torch.from_numpy(v))
            v.flags.writeable = False  # shared by every later call: nobody may change it
            if len(self._known) >= self.limit:
                self._known.clear()
            self._known[key] = hit
        return hit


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


# -- checks of a loaded file ---------------------------------------------------------------------
#: Largest weight magnitude a loaded network may hold: no network trained here comes near it, and
#: a few layers of larger ones push the outputs past float32's range (inf, then NaN).
WEIGHT_LIMIT = 1e6
#: Largest |exp_avg| / sqrt(exp_avg_sq) of a loaded Adam state (any real one is under 7.3).
ADAM_RATIO = 100.0


def check_network(state: Any, what: str) -> None:
    """Refuse a saved network whose weights are not all finite and within ``WEIGHT_LIMIT``
    (loaded, NaN weights would only fail later, in ``act``)."""
    if not isinstance(state, Mapping):
        raise ValueError(f"{what} {shown(state)}: expected a table of weight tensors")
    for name, t in state.items():
        if not isinstance(t, torch.Tensor) or not t.dtype.is_floating_point:
            raise ValueError(f"{what}.{name}: expected a tensor of weights")
        if not bool((t.abs() <= WEIGHT_LIMIT).all()):  # NaN fails the comparison too
            raise ValueError(
                f"{what}.{name}: a weight is not finite or of magnitude over {WEIGHT_LIMIT:g}"
            )


def check_optimizer(saved: Any, fresh: torch.optim.Optimizer, what: str) -> None:
    """Refuse a saved Adam state that ``fresh`` (built from the file's parameters) could not
    step from: other parameter groups, or moments of another shape, not finite, a negative
    second moment, or a step count outside 0..2**53."""
    mine = fresh.state_dict()
    if not isinstance(saved, Mapping) or set(saved) != set(mine):
        raise ValueError(f"{what} {shown(saved)}: expected the fields {sorted(mine)}")
    groups = saved["param_groups"]
    if not isinstance(groups, list) or len(groups) != len(mine["param_groups"]):
        raise ValueError(f"{what}.param_groups: expected {len(mine['param_groups'])} groups")
    for i, (g, m) in enumerate(zip(groups, mine["param_groups"])):
        if not isinstance(g, Mapping):
            raise ValueError(f"{what}.param_groups[{i}] {shown(g)}: expected a table")
        for key in set(g) & set(m):
            if g[key] != m[key]:
                raise ValueError(
                    f"{what}.param_groups[{i}].{key}={shown(g[key])}: expected {shown(m[key])} "
                    "(the file's own parameters)"
                )
    shapes = [p.shape for group in fresh.param_groups for p in group["params"]]
    state = saved["state"]
    if not isinstance(state, Mapping):
        raise ValueError(f"{what}.state {shown(state)}: expected a table per parameter")
    for k, entry in state.items():
        _check_moments(k, entry, shapes, f"{what}.state[{shown(k)}]")


def _check_moments(k: Any, entry: Any, shapes: list, what: str) -> None:
    """One parameter's Adam state: ``step``, ``exp_avg``, ``exp_avg_sq`` (see check_optimizer)."""
    if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < len(shapes):
        raise ValueError(f"{what}: expected a parameter index in 0..{len(shapes) - 1}")
    if not isinstance(entry, Mapping) or set(entry) != {"step", "exp_avg", "exp_avg_sq"}:
        raise ValueError(f"{what} {shown(entry)}: expected step, exp_avg and exp_avg_sq")
    step = entry["step"]
    if not isinstance(step, torch.Tensor) or step.numel() != 1:
        raise ValueError(f"{what}.step {shown(step)}: expected a one-number tensor")
    count(float(step) if step.dtype.is_floating_point else int(step), f"{what}.step")
    for key in ("exp_avg", "exp_avg_sq"):
        t = entry[key]
        if not isinstance(t, torch.Tensor) or t.shape != shapes[k] or not t.is_floating_point():
            raise ValueError(f"{what}.{key}: expected a float tensor of shape {tuple(shapes[k])}")
        square = key == "exp_avg_sq"  # a running mean of squares: never negative
        if not bool(((t >= 0 if square else t == t) & torch.isfinite(t)).all()):
            raise ValueError(f"{what}.{key}: a value is not finite{' or is < 0' if square else ''}")
    # Adam's moments of one gradient history obey |m| <= ~7.3 sqrt(v) (Cauchy-Schwarz, betas 0.9
    # and 0.999): a first moment far above it would step the weights to inf
    m, v = entry["exp_avg"].double(), entry["exp_avg_sq"].double()
    if not bool((m.abs() <= ADAM_RATIO * v.sqrt() + 1e-30).all()):
        raise ValueError(f"{what}.exp_avg: a first moment over {ADAM_RATIO} sqrt(exp_avg_sq)")


def check_bits(t: Any, n: int, what: str) -> None:
    """Refuse stored states that are not rows of ``n`` bits 0/1."""
    if not isinstance(t, torch.Tensor) or t.ndim != 2 or t.shape[1] != n:
        raise ValueError(f"{what}: expected rows of {n} bits")
    if not bool(((t == 0) | (t == 1)).all()):
        raise ValueError(f"{what}: a value is not a bit 0/1")


def check_range(t: Any, low: float, high: float, what: str) -> None:
    """Refuse stored values outside ``[low, high]`` (NaN included)."""
    if not isinstance(t, torch.Tensor) or not bool(((t >= low) & (t <= high)).all()):
        raise ValueError(f"{what}: a value is outside [{low:g}, {high:g}] or not finite")


def loaded(path: str | Path, what: str, load: Any) -> Any:
    """``load()``, its refusals named by ``path``; anything a corrupt file makes torch, torchrl
    or numpy raise instead (they raise many kinds) becomes a ValueError naming ``path`` and
    ``what`` too, so a hand-edited file never reaches a traceback."""
    try:
        return load()
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from e
    except (KeyError, TypeError, AttributeError, IndexError, RuntimeError, OverflowError) as e:
        raise ValueError(f"{path}: corrupt {what} ({type(e).__name__}: {str(e)[:200]})") from e
