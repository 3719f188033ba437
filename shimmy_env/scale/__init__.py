"""Scale-out on Ray (the ``[scale]`` extra): sharded evaluations and sweeps, training studies
over seeds and overrides, and hyperparameter search.

* :mod:`~shimmy_env.scale.cluster` - connecting (:func:`ray_session`) and the resources of a
  task (1 CPU, one numba / OpenMP / torch thread);
* :mod:`~shimmy_env.scale.shards` - :func:`ray_runner`, the grid of
  :func:`shimmy_env.evaluation.evaluate` cut into shards of episodes, merged bit-identically;
* :mod:`~shimmy_env.scale.sweep` - :func:`sharded_sweep`, the physics sweep cut by speeds;
* :mod:`~shimmy_env.scale.study` - :func:`run_study`, trials (seed x override) trained and
  evaluated on the held-out grid (``shimmy-env study``);
* :mod:`~shimmy_env.scale.tune` - :func:`run_tune`, Optuna TPE with pruning on the validation
  grid, as Optuna storage workers on Ray (``shimmy-env tune``);

Only these modules import ``ray``, and only inside functions: the package imports without it
(:func:`require_ray` names the extra to install).
"""

from __future__ import annotations

from .cluster import RAY_PIN, TASK_ENV, ScaleError, cluster_cpus, ray_session, require_ray, single_thread
from .shards import ray_runner, shard_bounds

__all__ = ["RAY_PIN", "TASK_ENV", "ScaleError", "cluster_cpus", "ray_runner", "ray_session", "require_ray",
           "shard_bounds", "single_thread"]
