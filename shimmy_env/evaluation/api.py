"""The evaluation run: :func:`evaluate` (controllers x grid, the passive reference sweep,
resume from ``episodes.csv``, representative time histories)."""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..control import Controller, ControllerConfig, PassiveController, PolicyLike, make_controller
from ..outlock import output_lock
from .chunking import n_pieces, rollout_in_pieces
from .grid import EvalGrid
from .metrics import episode_metrics
from .results import EpisodeTable, EvaluationResult, Trace, episode_table
from .rollout import probe, rollout, trace_of
from .store import reusable, set_aside, write_csv
from .summary import passive_sweep, summarize

__all__ = ["DEFAULT_CONTROLLERS", "POLICY_ENV_KEYS", "ChunkRunner", "evaluate", "run_chunk", "split_controller_specs"]

#: Runs the chunks of controllers of an evaluation somewhere else (e.g. sharded over a Ray
#: cluster, :mod:`shimmy_env.scale`): ``runner(chunks, policies, specs, grid, T, c_max)`` with
#: ``chunks`` the lists of controller names, ``policies`` / ``specs`` by name, the grid, the
#: control period ``T`` [s] and the damper bound ``c_max`` [N m s/rad]; it yields, chunk by
#: chunk in order, the :class:`EpisodeTable` of every controller of the chunk (in chunk order,
#: all grid points, episode order), each episode computed as :func:`run_chunk` computes it.
ChunkRunner = Callable[[Sequence[Sequence[str]], Mapping[str, Any], Mapping[str, str], EvalGrid, float, float],
                       Iterator[Sequence[EpisodeTable]]]

#: Controllers evaluated by default (the paper's passive set and the three baselines).
DEFAULT_CONTROLLERS: tuple[str, ...] = ("passive:50", "passive:100", "passive:150", "passive:200",
                                        "scheduled", "onoff", "clipped")


def split_controller_specs(items: Sequence[str]) -> list[str]:
    """Split comma lists of specs, keeping ``key=value`` parameters with their spec.

    ``["passive:50,onoff:threshold=1e-3,low=0,clipped"]`` -> ``["passive:50",
    "onoff:threshold=1e-3,low=0", "clipped"]``.
    """
    out: list[str] = []
    for item in items:
        for tok in str(item).split(","):
            tok = tok.strip()
            if not tok:
                continue
            if "=" in tok and ":" not in tok.split("=")[0] and out and not tok.lower().endswith(".zip"):
                out[-1] = out[-1] + "," + tok
            else:
                out.append(tok)
    return out


def _spec_of(policy: Any, name: str) -> str:
    """The resume key of a policy: its ``fingerprint`` (SB3 models: path + file hash) or ``spec``."""
    spec = getattr(policy, "fingerprint", None) or getattr(policy, "spec", None)
    if isinstance(spec, str) and spec:
        return spec
    return f"{type(policy).__module__}.{type(policy).__qualname__}:{name}"


def _check_policy(name: str, policy: Any, obs_shape: tuple[int, ...], config: ControllerConfig,
                  env_kwargs: Mapping[str, Any], allow_env_mismatch: bool = False) -> list[str]:
    """Raise ValueError if the policy cannot run in the evaluation env; returns the differences
    between its training env and the evaluation env when ``allow_env_mismatch`` lets it run."""
    if not callable(getattr(policy, "predict", None)):
        raise ValueError(f"controller {name!r} ({policy!r}) has no predict(obs, state, episode_start, deterministic)")
    train_kw = getattr(policy, "train_env_kwargs", None)
    bad: list[str] = []
    if isinstance(train_kw, Mapping):
        bad = _env_mismatch(train_kw, env_kwargs)
        if bad and not allow_env_mismatch:
            raise ValueError(f"controller {name!r} was trained in a different env ({'; '.join(bad)}); evaluate "
                             "it with the same settings (EvalGrid.env_kwargs, or --env / --env-kwargs / "
                             "--control-period / --observation-mode on the command line), or allow the mismatch "
                             "(--allow-env-mismatch)")
    shape = getattr(policy, "observation_shape", None)
    if not isinstance(shape, tuple):
        space = getattr(getattr(policy, "model", policy), "observation_space", None)
        shape = tuple(getattr(space, "shape", ()) or ())
    if shape and shape != obs_shape:
        raise ValueError(f"controller {name!r} expects observations of shape {shape}, but the evaluation env "
                         f"gives {obs_shape} (set EvalGrid.env_kwargs, e.g. observation_mode, to match its "
                         "training env)")
    if isinstance(policy, Controller):
        c = policy.config
        if (c.c_min, c.c_max, c.observation_mode) != (config.c_min, config.c_max, config.observation_mode) \
                or c.obs_codec != config.obs_codec:
            raise ValueError(f"controller {name!r} was built for damper range [{c.c_min:g}, {c.c_max:g}] / "
                             f"observation mode {c.observation_mode!r}, which differ from the evaluation env's "
                             f"[{config.c_min:g}, {config.c_max:g}] / {config.observation_mode!r}")
    return bad


#: Env arguments that change what a policy observes or what its action does: a model must be
#: evaluated with the values it was trained with.
POLICY_ENV_KEYS: tuple[str, ...] = ("observation_mode", "control_period_s", "c_min", "c_max", "dtau",
                                    "actuator_tau_s", "rate_limit", "params", "theta_limit_rad", "encoder_bits",
                                    "sensor_noise", "track_rms_m", "track_length_m", "measurement_delay_steps",
                                    "mr_saturation")


def _env_mismatch(train: Mapping[str, Any], evalkw: Mapping[str, Any]) -> list[str]:
    """Keys of :data:`POLICY_ENV_KEYS` whose effective values differ (defaults filled in)."""
    import dataclasses

    from ..envs.config import EnvConfig, SensorNoise, resolve_params

    defaults = {f.name: f.default for f in dataclasses.fields(EnvConfig)}
    out = []
    for k in POLICY_ENV_KEYS:
        default = defaults.get(k)
        a, b = train.get(k, default), evalkw.get(k, default)
        if k == "params":
            try:
                same = resolve_params(a) == resolve_params(b)
            except (TypeError, ValueError):
                same = a == b
        elif k == "sensor_noise":
            try:
                same = SensorNoise.from_any(a) == SensorNoise.from_any(b)
            except (TypeError, ValueError):
                same = a == b
        else:
            try:
                same = a == b or (a is not None and b is not None and float(a) == float(b))
            except (TypeError, ValueError):
                same = False
        if not same:
            out.append(f"{k}: trained with {a!r}, evaluating with {b!r}")
    return out


def _default_trace_point(grid: EvalGrid) -> int:
    V, F, S = grid.points()
    sp = np.array(grid.speeds_kmh)
    v = sp[np.argmin(np.abs(sp - 150.0))]
    fp = min(grid.free_plays_rad)
    ics = np.array(grid.selected_ic_scales)
    ic = ics[np.argmin(np.abs(ics - 1.0))]
    return int(np.flatnonzero((V == v) & (F == fp) & (S == ic))[0])


def evaluate(
    controllers: Mapping[str, PolicyLike] | Sequence[str],
    grid: EvalGrid | None = None,
    *,
    out_dir: str | Path | None = None,
    resume: bool = True,
    progress: bool = False,
    traces: bool = True,
    trace_point: int | None = None,
    max_envs: int = 12_000,
    command: str = "",
    runner: ChunkRunner | None = None,
    allow_env_mismatch: bool = False,
) -> EvaluationResult:
    """Run controllers over the grid, with the passive sweep as the reference.

    Parameters
    ----------
    controllers : mapping name -> policy, or sequence of spec strings
        Policies with ``predict(obs, state, episode_start, deterministic)`` (controllers of
        :mod:`shimmy_env.control`, SB3 models, ...) or spec strings, by name; or a list of
        specs for :func:`shimmy_env.control.make_controller` (the spec is the name).
    grid : EvalGrid, optional
        Default: the standard grid (30 speeds x 5 free plays x 6 ICs, 5 s episodes).
    out_dir : str or Path, optional
        Where ``episodes.csv`` is appended per chunk of controllers (and, with
        :func:`write_outputs`, the summary, report and figures).  None: nothing written.
    resume : bool
        Reuse complete rows of the same controllers (name and spec) on the same grid from
        ``out_dir/episodes.csv`` instead of re-running them.
    progress : bool
        Progress over simulated control steps on stderr (:func:`shimmy_env.progress.progress_bar`).
    traces : bool
        Also run one representative episode per controller and keep its time history.
    trace_point : int, optional
        Grid-point index of that episode; default the speed nearest 150 km/h, the smallest
        free play, the IC nearest +1 x paper IC.
    max_envs : int
        Most envs in one vector env (controllers are grouped into chunks below this).
    command : str
        Command line to record in the result (for the report).
    runner : ChunkRunner, optional
        Runs the chunks of controllers elsewhere (:data:`ChunkRunner`; e.g.
        :func:`shimmy_env.scale.ray_runner`); default here, in this process.  The results,
        ``episodes.csv`` (written chunk by chunk in the same order) and the summaries are
        the same either way.
    allow_env_mismatch : bool
        Run models whose training env differs from the grid's env (robustness studies);
        the differences are recorded in ``EvaluationResult.env_mismatch`` and the report.

    Returns
    -------
    EvaluationResult
    """
    t0 = time.perf_counter()
    grid = EvalGrid() if grid is None else grid
    config, T, obs_shape = probe(grid.env_kwargs)
    # --- the requested controllers
    if isinstance(controllers, Mapping):
        policies: dict[str, Any] = {n: make_controller(p, config) if isinstance(p, str) else p
                                    for n, p in controllers.items()}
    else:
        specs_in = list(controllers)
        if not specs_in:
            raise ValueError("no controllers to evaluate")
        policies = {}
        for s in specs_in:
            if s not in policies:
                policies[s] = make_controller(s, config)
    if not policies:
        raise ValueError("no controllers to evaluate")
    mismatch: dict[str, list[str]] = {}
    for name, pol in policies.items():
        diff = _check_policy(name, pol, obs_shape, config, grid.env_kwargs, allow_env_mismatch)
        if diff:
            mismatch[name] = diff
    requested = tuple(policies)
    specs = {n: _spec_of(p, n) for n, p in policies.items()}
    # --- the passive sweep (shares runs with requested passive controllers of the same spec)
    c_values = grid.sweep_values(config.c_min, config.c_max)
    sweep_names: list[str] = []
    all_pols: dict[str, Any] = dict(policies)
    all_specs = dict(specs)
    for c in c_values:
        pc = PassiveController(c, config)
        nm = pc.spec
        if nm in all_pols and all_specs[nm] != pc.spec:
            nm = f"sweep:{pc.spec}"
        if nm not in all_pols:
            all_pols[nm] = pc
            all_specs[nm] = pc.spec
        sweep_names.append(nm)
    lock: contextlib.AbstractContextManager[Any] = contextlib.nullcontext()
    if out_dir is not None:
        lock = output_lock(out_dir, command or "evaluate")
    with lock:  # one writer per output folder (OutputLocked otherwise)
        # --- resume
        csv_path = Path(out_dir) / "episodes.csv" if out_dir is not None else None
        done: dict[str, EpisodeTable] = {}
        if csv_path is not None and resume:
            done = reusable(csv_path, grid, all_specs)
        elif csv_path is not None and csv_path.exists():
            set_aside(csv_path)
        reused = tuple(n for n in all_pols if n in done)
        # batch-capable policies first (the order of the rows in episodes.csv)
        todo = [n for n in all_pols if n not in done]
        todo = [n for n in todo if _batches(all_pols[n])] + [n for n in todo if not _batches(all_pols[n])]
        # --- run
        V, F, S = grid.points()
        n = V.size
        seeds = grid.seed + np.arange(n, dtype=np.int64)
        n_steps, _, _ = grid.step_counts(T)
        per_chunk = max(1, int(max_envs) // max(1, n))
        chunks = [todo[i:i + per_chunk] for i in range(0, len(todo), per_chunk)]
        trace_names = list(requested) if traces else []
        pieces = [n_pieces(n, len(ch), max_envs) for ch in chunks]  # more than 1 when the grid exceeds max_envs
        total = n_steps * ((sum(pieces) if runner is None else 0) + (1 if trace_names else 0))
        bar: Any = None
        if progress and total:
            from ..progress import progress_bar
            from ..warmup import ensure_compiled

            ensure_compiled()  # a cold numba cache: say so, compile, then start the bar (its ETA excludes it)

            bar = progress_bar(total, "evaluate", "step", stream=sys.stderr)  # plain lines unless a terminal
        tick = bar.update if bar is not None else None
        results: dict[str, EpisodeTable] = dict(done)
        trace_out: dict[str, Trace] = {}
        def local_chunks() -> Iterator[Sequence[EpisodeTable]]:
            for chunk in chunks:
                if bar is not None:
                    bar.set_description(f"evaluate [{', '.join(chunk)[:60]}]")
                yield run_chunk([all_pols[nm] for nm in chunk], chunk, [all_specs[nm] for nm in chunk], grid,
                                V, F, S, seeds, T, config.c_max, tick, max_envs=max_envs)

        try:
            ran = local_chunks() if runner is None else runner(
                chunks, {nm: all_pols[nm] for nm in todo}, {nm: all_specs[nm] for nm in todo}, grid, T, config.c_max)
            for c, new in enumerate(ran):  # run to the end: a runner may clean up after its last chunk
                for nm, tab in zip(chunks[c], new):
                    results[nm] = tab
                if csv_path is not None:
                    write_csv(csv_path, EpisodeTable.concat(list(new)), record=True)
            # --- representative time histories: one episode per requested controller, same rollout
            if trace_names:
                j = _default_trace_point(grid) if trace_point is None else int(trace_point)
                if not 0 <= j < n:
                    raise ValueError(f"trace_point = {trace_point} is not a grid-point index in [0, {n})")
                sl = slice(j, j + 1)
                t_axis: NDArray[np.float64] = (np.arange(n_steps, dtype=np.float64) + 1.0) * T
                if bar is not None:
                    bar.set_description("evaluate [time histories]")
                _, tr = rollout([all_pols[nm] for nm in trace_names], V[sl], F[sl], S[sl], seeds[sl], grid, T, tick,
                                trace=True)
                trace_out = {nm: trace_of(nm, tr, p, V[j], F[j], S[j], t_axis) for p, nm in enumerate(trace_names)}
        finally:
            if bar is not None:
                bar.close()
    sweep = passive_sweep(results, c_values, sweep_names, config.c_max)
    summaries = {nm: summarize(nm, results[nm], sweep, specs[nm], suppression_ratio=grid.suppression_ratio,
                               horizon_s=n_steps * T) for nm in requested}
    names_out = list(dict.fromkeys([*requested, *sweep_names]))
    episodes = EpisodeTable.concat([results[nm] for nm in names_out])
    return EvaluationResult(
        grid=grid, controllers=requested, specs={nm: all_specs[nm] for nm in names_out}, episodes=episodes,
        summaries=summaries, sweep=sweep, traces=trace_out, c_min=config.c_min, c_max=config.c_max,
        control_period_s=T, t_end_s=n_steps * T, elapsed_s=time.perf_counter() - t0, reused=reused,
        command=command, params=config.params, env_mismatch=mismatch,
    )


def run_chunk(policies: Sequence[PolicyLike], names: Sequence[str], specs: Sequence[str], grid: EvalGrid,
              V: NDArray[np.float64], F: NDArray[np.float64], S: NDArray[np.float64], seeds: NDArray[np.int64],
              T: float, c_max: float, tick: Callable[[int], None] | None = None,
              episode0: int = 0, max_envs: int | None = None) -> list[EpisodeTable]:
    """The episode tables of a chunk of controllers over grid points (one rollout).

    Parameters
    ----------
    policies, names, specs : sequences
        The policies, their names and resume specs (same order).
    grid : EvalGrid
    V, F, S : ndarray (n,)
        Speed [km/h], free play [rad] and IC scale of the grid points run (all of them, or a
        contiguous shard of them).
    seeds : ndarray (n,)
        Their env seeds (``grid.seed`` + the grid-point index).
    T : float
        Control period [s].
    c_max : float
        Upper damper bound [N m s/rad].
    tick : callable, optional
        Progress, called with 1 per step.
    episode0 : int
        Grid-point index of the first point (the ``episode`` column starts there).
    max_envs : int, optional
        Most envs in one vector env: the points are run in pieces when the chunk exceeds it
        (results identical to one rollout; default: one rollout).

    Returns
    -------
    list of EpisodeTable
        One per policy, in episode order.
    """
    n = V.size
    if max_envs is None:
        acc, _ = rollout(list(policies), V, F, S, seeds, grid, T, tick)
    else:
        acc = rollout_in_pieces(list(policies), V, F, S, seeds, grid, T, tick, max_envs)
    out = []
    for p, (nm, spec) in enumerate(zip(names, specs)):
        sub = acc.select(slice(p * n, (p + 1) * n))
        tab = episode_table(nm, spec, grid, episode_metrics(sub, F, grid, T, c_max), V, F, S, seeds)
        if episode0:
            tab = EpisodeTable({**tab.columns, "episode": tab["episode"] + np.int64(episode0)})
        out.append(tab)
    return out


def _batches(policy: Any) -> bool:
    return bool(getattr(policy, "supports_batch", True))
