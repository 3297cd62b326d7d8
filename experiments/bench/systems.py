"""The two systems the bench drives: sgxcs's XCS as ``sgxcs run`` builds it, and xcsf (the C-core
XCSF library on PyPI, ``pip install 'sgxcs[bench]'``) with the same parameters."""

from __future__ import annotations

from typing import Any

from experiments.bench.problems import task_seed

#: The reward of a correct multiplexer answer / of reaching food in the sgxcs envs.
REWARD = 1000.0
#: Steps after which a maze problem ends (the registered envs' time limit).
MAZE_STEPS = 50


def sgxcs_model(config: dict[str, Any], n_inputs: int, n_actions: int, seed: int):
    """The XCS ``sgxcs run`` builds for this config and seed."""
    from experiments.run.build import build_model

    return build_model(config.get("task", {}), n_inputs, n_actions, task_seed(seed))


def xcsf_params(xcs_config, seed: int, single_step: bool) -> dict[str, Any]:
    """xcsf 1.5 parameters equal to an sgxcs ``XCSConfig`` (rewards scaled to 1: e0 = ε0/1000).

    Differences xcsf has no switch for: its ternary mutation is free (a '#' becomes a random
    bit) at a rate that self-adapts (log-normal, per classifier) instead of niche mutation at a
    fixed μ; its crossover is uniform and its error update uses the prediction before the update
    (sgxcs's defaults too); a crossed child keeps its parent's prediction (sgxcs:
    ``child_prediction="parent"``; its default is the parents' mean, Butz & Wilson's); when
    neither parent subsumes a child, a random subsumer of [A] may (sgxcs:
    ``ga_subsumers="action_set"``); the prediction of a new classifier starts at 0 (p_I = 0).
    """
    c = xcs_config
    return {
        "x_dim": None,  # filled in by the caller
        "y_dim": 1,
        "n_actions": None,
        "omp_num_threads": 1,  # more threads are much slower on problems this small
        "random_state": int(seed),
        "pop_init": False,  # start empty and cover, as XCS does
        "pop_size": c.N,
        "loss_func": "mae",
        "e0": c.epsilon0 / REWARD,
        "alpha": c.alpha,
        "nu": c.nu,
        "beta": c.beta,
        "delta": c.delta,
        "theta_del": c.theta_del,
        "theta_sub": c.theta_sub,
        "init_fitness": c.f_init,
        "init_error": c.epsilon_init / REWARD,
        "set_subsumption": c.do_action_set_subsumption,
        "compaction": False,
        "m_probation": 1_000_000_000,
        "gamma": 0.0 if single_step else c.gamma,
        "teletransportation": MAZE_STEPS,
        "p_explore": 1.0,  # explore problems act at random, as sgxcs's do
        "ea": {
            "select_type": c.selection,
            "select_size": c.tournament_size,
            "theta_ea": c.theta_ga,
            "lambda": 2,
            "p_crossover": c.chi,
            "err_reduc": 1.0,
            "fit_reduc": 0.1,
            "subsumption": c.do_ga_subsumption,
            "pred_reset": False,
        },
        "condition": {"type": "ternary", "args": {"p_dontcare": c.p_hash, "bits": 1}},
        "action": {"type": "integer"},
        "prediction": {"type": "constant"},
    }


def xcsf_model(params: dict[str, Any], n_inputs: int, n_actions: int):
    import xcsf

    p = dict(params, x_dim=n_inputs, n_actions=n_actions)
    if p["ea"]["select_type"] == "roulette":
        p["ea"] = {k: v for k, v in p["ea"].items() if k != "select_size"}
    return xcsf.XCS(**p)


def xcsf_version() -> str | None:
    try:
        from importlib.metadata import version

        import xcsf  # noqa: F401
    except ImportError:
        return None
    try:
        return version("xcsf")
    except Exception:  # pragma: no cover - installed without metadata
        return "unknown"


def xcsf_model_params(params: dict[str, Any], n_inputs: int, n_actions: int) -> dict[str, Any]:
    """The parameters xcsf reports for the model it was given (what it really ran with)."""
    try:
        return xcsf_model(params, n_inputs, n_actions).get_params()
    except Exception as e:  # pragma: no cover - only informative
        return {"error": str(e)}
