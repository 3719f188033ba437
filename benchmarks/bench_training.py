"""Training-side speed: batched SB3 VecEnv adapter vs DummyVecEnv, measured in one run.

Collection speed = env-steps/s of random actions pushed through the SB3 VecEnv API
(``step_async`` / ``step_wait`` with auto-reset), the same ``n_envs`` and episode length for
both; no learning.  Also prints the env-steps/s and wall time of training runs from their
``meta.json`` (default: the shipped ``ppo_default`` and ``ppo_realistic`` policies'; pass the
seed runs' to get the training time per seed).

    OMP_NUM_THREADS=1 python benchmarks/bench_training.py [--n-envs 32] [--steps 200000] [--meta PATH ...]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def collect(venv, n_steps: int, seed: int = 0) -> float:  # type: ignore[no-untyped-def]
    """Env-steps/s of ``n_steps`` (summed over envs) random actions through ``venv``."""
    rng = np.random.default_rng(seed)
    n = venv.num_envs
    venv.seed(seed)
    venv.reset()
    # warm-up (numba compilation, caches)
    for _ in range(20):
        venv.step(rng.uniform(-1, 1, size=(n, 1)).astype(np.float32))
    iters = max(1, n_steps // n)
    acts = rng.uniform(-1, 1, size=(iters, n, 1)).astype(np.float32)
    t0 = time.perf_counter()
    for a in acts:
        venv.step(a)
    return iters * n / (time.perf_counter() - t0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-envs", type=int, default=32, help="envs per VecEnv (default 32, the PPO config's)")
    ap.add_argument("--steps", type=int, default=200_000, help="env-steps per measurement (batched)")
    ap.add_argument("--dummy-steps", type=int, default=40_000, help="env-steps per measurement (DummyVecEnv)")
    ap.add_argument("--max-episode-steps", type=int, default=1000)
    ap.add_argument("--ppo-steps", type=int, default=0,
                    help="also time PPO.learn (configs/ppo.yaml hyperparameters) for this many env-steps "
                         "with each VecEnv (default 0: off)")
    from shimmy_env.resources import policy_dir

    ap.add_argument("--meta", nargs="*",
                    default=[str(policy_dir() / name / "meta.json") for name in ("ppo_default", "ppo_realistic")],
                    help="meta.json of training runs, or their run directories (default: the shipped policies')")
    args = ap.parse_args(argv)

    import torch

    torch.set_num_threads(1)
    from stable_baselines3.common.env_util import make_vec_env

    import shimmy_env  # noqa: F401  (registers NLGShimmy-v0)
    from shimmy_env.envs.sb3_vec import NLGShimmySB3VecEnv

    batched = NLGShimmySB3VecEnv(num_envs=args.n_envs, max_episode_steps=args.max_episode_steps, seed=0)
    dummy = make_vec_env("NLGShimmy-v0", n_envs=args.n_envs, seed=0,
                         env_kwargs={"max_episode_steps": args.max_episode_steps})
    sb = collect(batched, args.steps)
    sd = collect(dummy, args.dummy_steps)
    batched.close()
    dummy.close()
    print(f"collection, random actions, n_envs={args.n_envs}, SB3 VecEnv API:")
    print(f"  NLGShimmySB3VecEnv (batched): {sb:12,.0f} env-steps/s")
    print(f"  DummyVecEnv(make_vec_env):    {sd:12,.0f} env-steps/s")
    print(f"  ratio batched / dummy:        {sb / sd:12.1f} x")
    ppo: dict[str, float] = {}
    if args.ppo_steps > 0:
        import tempfile

        from shimmy_env.train import load, train

        cfg = load("ppo")
        for kind in ("batched", "dummy"):
            raw = cfg.to_dict()
            raw["shimmy_env"].update(vec_env=kind, progress_bar=False, checkpoint_freq=10**9, max_wall_time_s=0.0)
            raw["shimmy_env"]["eval"]["freq"] = 10**9
            with tempfile.TemporaryDirectory() as tmp:
                run = train(raw, run_dir=Path(tmp) / kind, n_timesteps=args.ppo_steps).run_dir
                ppo[kind] = json.loads((run / "meta.json").read_text())["sessions"][-1]["env_steps_per_s"]
        print(f"PPO.learn ({args.ppo_steps:,} env-steps, packaged ppo config): batched {ppo['batched']:,.0f}, "
              f"dummy {ppo['dummy']:,.0f} env-steps/s, ratio {ppo['batched'] / ppo['dummy']:.2f} x")
    runs: dict[str, dict[str, float]] = {}
    for arg in args.meta:
        meta = Path(arg) / "meta.json" if Path(arg).is_dir() else Path(arg)
        if not meta.is_file():
            print(f"(no training meta.json at {meta})")
            continue
        m = json.loads(meta.read_text())
        sess = m.get("sessions", [])
        steps = sum(s["env_steps"] for s in sess)
        wall = m.get("wall_time_s_total", sum(s["wall_time_s"] for s in sess))
        runs[str(meta.parent)] = {"env_steps": steps, "wall_time_s": wall}
        print(f"training run {meta.parent}: {m.get('config_name', '?')} seed {m.get('seed')}, {m.get('algo')} "
              f"{steps:,} env-steps in {wall:.0f} s = {steps / wall:,.0f} env-steps/s ({m.get('vec_env')}, "
              f"n_envs={m.get('n_envs')}, {len(sess)} session(s), git {str(m.get('git_sha'))[:10]})")
        pre = m.get("pretrain")
        if isinstance(pre, dict):  # the imitation warm start runs before the PPO sessions
            pre_s = float(pre.get("demo_wall_time_s", 0.0)) + float(pre.get("bc_wall_time_s", 0.0))
            runs[str(meta.parent)]["pretrain_wall_time_s"] = pre_s
            print(f"  + warm start from {pre.get('controller')}: {int(pre.get('demo_env_steps', 0)):,} "
                  f"demonstration env-steps and cloning in {pre_s:.0f} s (total {wall + pre_s:.0f} s)")
    print(json.dumps({"n_envs": args.n_envs, "batched_steps_per_s": sb, "dummy_steps_per_s": sd,
                      "ratio": sb / sd, "ppo_learn_steps_per_s": ppo,
                      "training_runs": runs}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
