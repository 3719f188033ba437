"""Driver of the lost-node test's sharded evaluation (run as a script, a Ray driver of its own):
``python node_loss_driver.py ADDRESS OUT GATE``.

Connects to the cluster at ADDRESS, evaluates :data:`CONTROLLERS` on :data:`GRID` in
:data:`N_SHARDS` shards into OUT, each controller wrapped in :class:`GatedPolicy`: the first
step of a shard's task writes ``GATE/started-<node id>-<task id>``; on the node named by
``GATE/doomed`` the shard then sleeps (until the test removes that node), elsewhere it waits
for ``GATE/go`` (so that the first shard holds the head's CPU and the next one goes to the
doomed node).  The wrappers change no action: the episodes are those of the plain specs.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

from shimmy_env.evaluation import EvalGrid

#: The evaluation of the test (both the clean local run and the run on the cluster).
GRID = EvalGrid(speeds_kmh=(60.0, 150.0, 250.0), free_plays_rad=(5e-4, 3e-3), ic_scales=(1.0, -5.0), t_end_s=0.4,
                steady_window_s=0.2, passive_sweep=(0.0, 100.0, 200.0))
CONTROLLERS = ("scheduled", "onoff")
N_SHARDS = 3
WAIT_S = 120.0


class GatedPolicy:
    """``policy`` with a gate at the first step of each task (see the module docstring)."""

    def __init__(self, policy: Any, gate: str) -> None:
        self.policy, self.gate, self.opened = policy, gate, False
        self.spec = getattr(policy, "spec", None)
        self.supports_batch = getattr(policy, "supports_batch", True)

    def _open(self) -> None:
        import ray

        ctx = ray.get_runtime_context()
        node = ctx.get_node_id()
        gate = Path(self.gate)
        (gate / f"started-{node}-{ctx.get_task_id()}").touch()
        doomed = (gate / "doomed").read_text().strip()
        t0 = time.monotonic()
        while time.monotonic() - t0 < WAIT_S:
            if node != doomed and (gate / "go").exists():
                break
            time.sleep(0.05)
        self.opened = True

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
        """The wrapped policy's actions (after the gate, at the first call)."""
        if not self.opened:
            self._open()
        return self.policy.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)


def main(address: str, out: str, gate: str) -> int:
    """Evaluate on the cluster at ``address``; 0 when done."""
    import ray

    from shimmy_env.control import make_controller
    from shimmy_env.evaluation import evaluate, write_outputs
    from shimmy_env.evaluation.rollout import probe
    from shimmy_env.scale import ray_runner

    config, _, _ = probe(GRID.env_kwargs)
    ray.init(address=address, include_dashboard=False, log_to_driver=False)
    try:
        me = ray.get_runtime_context().get_node_id()
        others = [n["NodeID"] for n in ray.nodes() if n["Alive"] and n["NodeID"] != me]
        assert len(others) == 1, others
        (Path(gate) / "doomed").write_text(others[0] + "\n")
        pols = {s: GatedPolicy(make_controller(s, config), gate) for s in CONTROLLERS}
        res = evaluate(pols, GRID, out_dir=out, traces=False, runner=ray_runner(out, n_shards=N_SHARDS))
        write_outputs(res, out, plots=False)
    finally:
        ray.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:4]))
