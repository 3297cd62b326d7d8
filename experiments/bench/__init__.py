"""``sgxcs bench``: problems per second of sgxcs's XCS on the 6-, 11- and 20-multiplexer and
Woods2, side by side with xcsf (the C-core XCSF library on PyPI) when it is installed.

What is timed, per problem (see ``benchmarks/README.md``):

- The **raw loop**: the model alone on a pre-generated problem sequence (no gymnasium in the
  loop). Both systems see the *same* problems: the bit strings / start cells that the bundled
  config's env draws for ``--seed`` (the sequence ``sgxcs run CONFIG --seed S`` sees), and the
  same protocol: explore and exploit problems alternate, explore first.

  * explore (learning) problem: act at random + learn (update of [A], subsumption, GA), for
    both systems. This is the headline column and its ratio.
  * exploit problem: greedy act only. sgxcs learns nothing on exploit problems (as in
    ``sgxcs run``); xcsf is driven the same way (``decision`` without ``update``), so neither
    learns there. (xcsf's own experiment loop *does* update [A] on exploit trials; that is not
    what is timed here.)

  The time of each problem is accumulated by mode, so the table shows explore/s, exploit/s and
  the alternating total.
- The **run path**: ``sgxcs run`` itself (gymnasium env, encoder, agent, runner, trials.csv)
  on the same config, N, seed and number of problems: what a user of the command gets. Its
  ratio to the raw loop is the env + runner overhead.

Speed figures come from this command, which runs the baseline in the same process; tests never
assert timings.

Modules, one job each: ``problems`` (the problems and their sequences, from the envs),
``systems`` (sgxcs's XCS and xcsf with equal parameters), ``loops`` (the raw loops), ``timing``
(one problem end to end, a whole bench), ``tables`` (the text tables), ``command`` (the CLI).
Their public names are re-exported here and keep these names.
"""

from __future__ import annotations

from experiments.bench.loops import (
    Loop,
    exploit_mode,
    sgxcs_maze,
    sgxcs_mux,
    summarize,
    xcsf_greedy_ea,
    xcsf_maze,
    xcsf_mux,
)
from experiments.bench.problems import (
    PROBLEMS,
    MazeTask,
    MuxTask,
    Problem,
    bench_config,
    env_seed,
    make_env,
    maze_task,
    mux_task,
    problem_from_config,
    task_seed,
)
from experiments.bench.systems import (
    MAZE_STEPS,
    REWARD,
    sgxcs_model,
    xcsf_model,
    xcsf_model_params,
    xcsf_params,
    xcsf_version,
)
from experiments.bench.tables import PROTOCOL, format_tables, text_table
from experiments.bench.timing import bench_problem, machine, prepare, run_bench, run_path

__all__ = [
    "MAZE_STEPS", "PROBLEMS", "PROTOCOL", "REWARD", "Loop", "MazeTask", "MuxTask", "Problem",
    "bench_config", "exploit_mode", "xcsf_greedy_ea", "bench_problem",
    "env_seed", "format_tables", "machine",
    "make_env", "maze_task", "mux_task", "prepare", "problem_from_config",
    "run_bench", "run_path", "sgxcs_maze", "sgxcs_model", "sgxcs_mux", "summarize", "task_seed",
    "text_table", "xcsf_maze", "xcsf_model", "xcsf_model_params", "xcsf_mux", "xcsf_params",
    "xcsf_version",
]  # fmt: skip
