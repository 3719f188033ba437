"""An interrupted-then-resumed run trains as an uninterrupted one (issue #26, item 3, signals):
the same PPO updates and the same evaluation points, wherever Ctrl-C or SIGTERM lands (in a
rollout, in an update, in an evaluation); off-policy runs continue from a checkpoint with their
replay buffer; an interrupt before the model exists records the session and prints one line."""

from __future__ import annotations

import copy
import json
import os
import signal
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO, SAC  # noqa: E402
from stable_baselines3.common import callbacks as sb3_callbacks  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402

import shimmy_env.train.core as core  # noqa: E402
from shimmy_env.resources import config_dir  # noqa: E402
from shimmy_env.train import train  # noqa: E402
from shimmy_env.train.config import ConfigError  # noqa: E402
from shimmy_env.train.resume import resume_point  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
ROLLOUT = 2 * 64  # n_envs x n_steps [env-steps]
BUDGET = 10 * ROLLOUT
EVAL_FREQ = 320  # not a multiple of the rollout: evaluations fall inside rollouts
EVAL = {"freq": EVAL_FREQ, "speeds_kmh": [150.0], "free_plays_rad": [3.0e-3], "ic_scales": [1.0]}


def _ppo(n_timesteps: int = BUDGET, bound_actions: bool = False) -> dict[str, Any]:
    """The packaged ppo config (normalising) as a tiny run: 10 rollouts of 2 x 64 env-steps,
    one epoch of two minibatches, a validation episode every 320 env-steps.

    ``bound_actions`` off by default: its pull of the action mean runs at the start of the next
    rollout, so a run that *ends* at an update has not pulled yet while an interrupted run
    rewound to that update has; the bit-for-bit state comparisons below need the two equal.
    With the pull on (the packaged config), see the last test."""
    raw = yaml.safe_load((config_dir() / "ppo.yaml").read_text())
    raw["shimmy_env"]["bound_actions"] = bound_actions
    raw["NLGShimmy-v0"].update(n_timesteps=n_timesteps, n_envs=2, n_steps=64, batch_size=64, n_epochs=1,
                               policy_kwargs="dict(net_arch=[16], log_std_init=-1.0)")
    s = raw["shimmy_env"]
    s.update(checkpoint_freq=None, progress_bar=False, max_episode_steps=200, max_wall_time_s=0.0)
    s["eval"] = dict(EVAL)
    return raw


def _sac() -> dict[str, Any]:
    """The packaged sac config as a tiny run: 2 envs, 400 env-steps, learning from 100,
    checkpoints every 100, a validation episode every 200."""
    raw = yaml.safe_load((config_dir() / "sac.yaml").read_text())
    raw["NLGShimmy-v0"].update(n_timesteps=400, n_envs=2, learning_starts=100, batch_size=32, buffer_size=1000,
                               gradient_steps=1, policy_kwargs="dict(net_arch=[16], log_std_init=-1.0)")
    s = raw["shimmy_env"]
    s.update(checkpoint_freq=100, progress_bar=False, max_episode_steps=200, max_wall_time_s=0.0)
    s["eval"] = {**EVAL, "freq": 200}
    return raw


def _record(run: Path, cls: Any = PPO) -> tuple[int, list[int], int]:
    """(gradient updates of the saved model, evaluation timesteps, env-steps) of a run."""
    model = cls.load(str(run / "model.zip"), device="cpu")
    with np.load(run / "eval" / "evaluations.npz") as z:
        ts = [int(t) for t in z["timesteps"]]
    return int(model._n_updates), ts, int(model.num_timesteps)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, list[int], int]:
    run = tmp_path_factory.mktemp("clean") / "run"
    train(copy.deepcopy(_ppo()), run_dir=run)
    rec = _record(run)
    assert rec[0] == BUDGET // ROLLOUT and rec[1] == [320, 640, 960, 1280], rec  # the reference is as designed
    return rec


@pytest.fixture(scope="module")
def shorter_run(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """``(n) -> run directory`` of an uninterrupted run of n env-steps (made once per n)."""
    runs: dict[int, Path] = {}

    def get(n: int) -> Path:
        if n not in runs:
            runs[n] = tmp_path_factory.mktemp(f"clean{n}") / "run"
            train(copy.deepcopy(_ppo(n)), run_dir=runs[n])
        return runs[n]

    return get


def _same_state(a: Path, b: Path) -> None:
    """The models (policy and optimiser) and normalisation statistics of two runs are equal, bit for bit."""
    import torch

    ma, mb = (PPO.load(str(r / "model.zip"), device="cpu") for r in (a, b))
    assert ma.num_timesteps == mb.num_timesteps and ma._n_updates == mb._n_updates
    for x, y in ((ma.policy.state_dict(), mb.policy.state_dict()),
                 (ma.policy.optimizer.state_dict()["state"], mb.policy.optimizer.state_dict()["state"])):
        assert x.keys() == y.keys()
        for k in x:
            vx, vy = x[k], y[k]
            for u, v in (zip(vx.values(), vy.values()) if isinstance(vx, dict) else [(vx, vy)]):
                assert torch.equal(torch.as_tensor(u), torch.as_tensor(v)), k
    with np.load(a / "vecnormalize.npz") as za, np.load(b / "vecnormalize.npz") as zb:
        for k in za.files:
            assert np.array_equal(za[k], zb[k]), k


@pytest.fixture()
def default_sigterm() -> Iterator[None]:
    """SIGTERM at its default handler, which train() replaces (an earlier in-process ray.init
    leaves Ray's own, which train keeps)."""
    old = signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _interrupt(kind: str) -> None:
    if kind == "SIGTERM":
        os.kill(os.getpid(), signal.SIGTERM)  # the handler raises Terminated here, as a real one would
    raise KeyboardInterrupt


def _interrupt_at_step(monkeypatch: pytest.MonkeyPatch, steps: int, kind: str) -> None:
    """Interrupt once, from a callback, on the env step that brings num_timesteps to ``steps``."""
    armed = [True]

    class Interrupt(BaseCallback):
        def _on_step(self) -> bool:
            if armed[0] and self.model.num_timesteps == steps:
                armed[0] = False
                _interrupt(kind)
            return True

    make = core._callbacks

    def with_interrupt(*args: Any, **kwargs: Any) -> Any:
        cbs = make(*args, **kwargs)
        cbs.callbacks.append(Interrupt())
        return cbs

    monkeypatch.setattr(core, "_callbacks", with_interrupt)


def _interrupt_in_update(monkeypatch: pytest.MonkeyPatch, k: int, kind: str) -> None:
    """Interrupt once, in the k-th PPO update, right after its first gradient step (of two):
    the parameters and the optimiser are then partly updated."""
    calls = [0]
    original = PPO.train

    def train_interrupted(self: Any) -> None:
        calls[0] += 1
        if calls[0] != k:
            return original(self)
        opt = self.policy.optimizer
        step = opt.step

        def step_then_interrupt(*args: Any, **kwargs: Any) -> Any:
            out = step(*args, **kwargs)
            del opt.step  # back to the class's
            _interrupt(kind)
            return out

        opt.step = step_then_interrupt
        return original(self)

    monkeypatch.setattr(PPO, "train", train_interrupted)


def _interrupt_in_evaluation(monkeypatch: pytest.MonkeyPatch, k: int) -> None:
    """Ctrl-C in the middle of the k-th validation (its episodes are not all run)."""
    calls = [0]
    original = sb3_callbacks.evaluate_policy

    def evaluate_then_interrupt(*args: Any, **kwargs: Any) -> Any:
        calls[0] += 1
        if calls[0] == k:
            raise KeyboardInterrupt
        return original(*args, **kwargs)

    monkeypatch.setattr(sb3_callbacks, "evaluate_policy", evaluate_then_interrupt)


def _interrupted_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, where: str,
                     capsys: pytest.CaptureFixture[str]) -> tuple[Path, str]:
    run = tmp_path / "run"
    if where == "rollout":  # Ctrl-C 50 env-steps into the 4th rollout
        _interrupt_at_step(monkeypatch, 3 * ROLLOUT + 50, "SIGINT")
    elif where == "update":  # Ctrl-C in the 4th update (measured on main: one update short)
        _interrupt_in_update(monkeypatch, 4, "SIGINT")
    elif where == "update-sigterm":
        _interrupt_in_update(monkeypatch, 6, "SIGTERM")
    else:  # in the evaluation due at 640 env-steps (inside the 5th rollout)
        _interrupt_in_evaluation(monkeypatch, 2)
    if where.endswith("sigterm"):
        with pytest.raises(SystemExit) as exc:
            train(copy.deepcopy(_ppo()), run_dir=run)
        assert exc.value.code == 143
    else:
        assert train(copy.deepcopy(_ppo()), run_dir=run).status == "interrupted"
    monkeypatch.undo()
    return run, capsys.readouterr().err


@pytest.mark.usefixtures("default_sigterm")
@pytest.mark.parametrize("where", ["rollout", "update", "update-sigterm", "evaluation"])
def test_interrupted_and_resumed_run_trains_as_an_uninterrupted_one(
        uninterrupted: tuple[int, list[int], int], shorter_run: Any, tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], where: str) -> None:
    run, err = _interrupted_run(tmp_path, monkeypatch, where, capsys)
    meta = json.loads((run / "meta.json").read_text())
    saved = meta["num_timesteps"]
    # saved at the last finished update: a whole number of rollouts, and that many updates
    assert meta["status"] == "interrupted" and saved % ROLLOUT == 0 and saved > 0
    assert PPO.load(str(run / "model.zip"), device="cpu")._n_updates == saved // ROLLOUT
    # exactly the state an uninterrupted run has there (the partial update undone)
    _same_state(run, shorter_run(saved))
    lines = [ln for ln in err.splitlines() if ln.startswith(("interrupted", "terminated"))]
    assert len(lines) == 1 and "--resume" in lines[0], err
    if meta["sessions"][0].get("discarded_env_steps"):
        assert f"saving the model at {saved:,}, its last finished update" in lines[0]
    result = train(resume=run)
    assert result.status == "completed"
    assert _record(run) == uninterrupted  # the same updates, evaluation points and env-steps
    meta = json.loads((run / "meta.json").read_text())
    assert [s["started_from_steps"] for s in meta["sessions"]] == [0, saved]
    with np.load(run / "eval" / "domain.npz") as z:  # the domain metrics' points too
        assert [int(t) for t in z["timesteps"]] == uninterrupted[1]


def test_a_run_that_stops_itself_mid_rollout_is_saved_at_its_last_update(
        uninterrupted: tuple[int, list[int], int], shorter_run: Any, tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A callback that ends training inside a rollout (the wall-time limit does so): SB3 never
    trains on that rollout, so the run is saved at the update before, with its end-of-run
    validation point there."""
    class Stop(BaseCallback):
        def _on_step(self) -> bool:
            return self.model.num_timesteps != 3 * ROLLOUT + 50

    make = core._callbacks

    def with_stop(*args: Any, **kwargs: Any) -> Any:
        cbs = make(*args, **kwargs)
        cbs.callbacks.append(Stop())
        return cbs

    monkeypatch.setattr(core, "_callbacks", with_stop)
    run = tmp_path / "run"
    assert train(copy.deepcopy(_ppo()), run_dir=run).num_timesteps == 3 * ROLLOUT
    monkeypatch.undo()
    _same_state(run, shorter_run(3 * ROLLOUT))
    assert _record(run)[1] == [320, 384]  # the end-of-run point at the saved step
    train(resume=run)
    n_updates, evals, steps = uninterrupted
    assert _record(run) == (n_updates, sorted([*evals, 384]), steps)


def test_resume_from_a_checkpoint_inside_a_rollout(uninterrupted: tuple[int, list[int], int],
                                                   tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A run killed (no model.zip) after its checkpoint at 500 env-steps, inside the 4th rollout:
    the checkpoint holds the policy of the 3rd update, and the run continues from there."""
    run = tmp_path / "run"
    raw = _ppo()
    raw["shimmy_env"]["checkpoint_freq"] = 500
    train(copy.deepcopy(raw), run_dir=run)
    (run / "model.zip").unlink()
    for f in (run / "checkpoints").glob("*_1000_steps.*"):
        f.unlink()
    meta = json.loads((run / "meta.json").read_text())
    meta.update(status="running", num_timesteps=0, sessions=[])
    (run / "meta.json").write_text(json.dumps(meta))
    train(resume=run)
    assert "from ckpt_500_steps.zip (384 steps: its last finished update; the file counts 500)" in (
        capsys.readouterr().err)
    assert _record(run) == uninterrupted


@pytest.mark.usefixtures("default_sigterm")
def test_off_policy_resumes_from_its_checkpoint_with_its_replay_buffer(tmp_path: Path) -> None:
    """SAC: model.zip holds no replay buffer, so an interrupted run continues from its last
    checkpoint (with the buffer), one vector step back; the updates and evaluations are an
    uninterrupted run's."""
    clean = tmp_path / "clean"
    train(copy.deepcopy(_sac()), run_dir=clean)
    n_updates, evals, steps = _record(clean, SAC)
    assert n_updates == (400 - 100) // 2 and evals == [200, 400], (n_updates, evals)  # one per step past 100
    run = tmp_path / "run"
    calls = [0]
    original = SAC.train

    def train_then_interrupt(self: Any, *args: Any, **kwargs: Any) -> None:
        calls[0] += 1
        original(self, *args, **kwargs)
        if calls[0] == 80:  # at 260 env-steps
            raise KeyboardInterrupt

    SAC.train = train_then_interrupt  # type: ignore[method-assign]
    try:
        assert train(copy.deepcopy(_sac()), run_dir=run).status == "interrupted"
    finally:
        SAC.train = original  # type: ignore[method-assign]
    train(resume=run)
    assert _record(run, SAC) == (n_updates, evals, steps)
    meta = json.loads((run / "meta.json").read_text())
    assert [s["started_from_steps"] for s in meta["sessions"]] == [0, 198]  # ckpt_200, one vector step back


def test_off_policy_without_a_checkpoint_is_refused(tmp_path: Path) -> None:
    (tmp_path / "model.zip").write_bytes(b"")
    meta = {"status": "interrupted", "num_timesteps": 300}
    with pytest.raises(ConfigError, match="off-policy run continues from a checkpoint.*holds no replay buffer"):
        resume_point(tmp_path, meta, [], lambda c: None, lambda c: None, 1000, replay=2)


def test_resume_point_continues_from_the_last_finished_update(tmp_path: Path) -> None:
    ck = tmp_path / "checkpoints"
    ck.mkdir()
    import zipfile

    def ckpt(n: int) -> tuple[Path, int]:
        with zipfile.ZipFile(ck / f"ckpt_{n}_steps.zip", "w") as z:
            z.writestr("data", "x")
            z.writestr("policy.pth", "x")
        return ck / f"ckpt_{n}_steps.zip", n

    none = lambda c: None  # noqa: E731
    running = {"status": "running", "num_timesteps": 0}
    # on-policy, rollouts of 128: a checkpoint inside the 4th rollout (or on its last step) has 3 updates
    for n, start in ((500, 384), (512, 384), (513, 512), (128, 0)):
        point = resume_point(tmp_path, running, [ckpt(n)], none, none, 2000, rollout=128)
        assert (point.steps, point.saved_steps) == (start, None if start == n else n)
    # model.zip saved at an update wins the tie with a checkpoint inside the next rollout
    with zipfile.ZipFile(tmp_path / "model.zip", "w") as z:
        z.writestr("data", "x")
        z.writestr("policy.pth", "x")
    stopped = {"status": "interrupted", "num_timesteps": 384}
    assert resume_point(tmp_path, stopped, [ckpt(500)], none, none, 2000, rollout=128).from_final_model
    assert not resume_point(tmp_path, stopped, [ckpt(640)], none, none, 2000, rollout=128).from_final_model
    # off-policy: only a checkpoint with its replay buffer, one vector step back
    rb = ck / "ckpt_replay_buffer_200_steps.pkl"
    rb.write_bytes(b"\x80\x05K\x01.")
    point = resume_point(tmp_path, stopped, [ckpt(200)], none, lambda c: rb, 2000, replay=2)
    assert (point.path.name, point.steps, point.replay_buffer) == ("ckpt_200_steps.zip", 198, rb)
    with pytest.raises(ConfigError, match="ckpt_200_steps.zip has no replay buffer"):
        resume_point(tmp_path, stopped, [ckpt(200)], none, none, 2000, replay=2)


# ---------------------------------------------------------------------------- before learn()
def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
            "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}


def _run_until(tmp_path: Path, patch: str, target: str) -> subprocess.CompletedProcess[str]:
    """``shimmy_env.train.cli.main`` of the tiny ppo run in a subprocess where ``target`` (a
    function of ``shimmy_env.train.core``) first sends the process ``patch`` (a signal name)."""
    conf = tmp_path / "tiny.yaml"
    conf.write_text(yaml.safe_dump(_ppo()))
    script = textwrap.dedent(f"""
        import os, signal, sys, time
        import shimmy_env.train.core as core
        from shimmy_env.train.cli import main
        original = getattr(core, {target!r})
        def interrupted(*args, **kwargs):
            os.kill(os.getpid(), signal.{patch})
            time.sleep(30)  # the signal arrives here
            return original(*args, **kwargs)
        setattr(core, {target!r}, interrupted)
        sys.exit(main(["--config", {str(conf)!r}, "--run-dir", {str(tmp_path / 'run')!r}]))
    """)
    return subprocess.run([sys.executable, "-c", script], env=_env(), capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("sig, status", [("SIGTERM", 143), ("SIGINT", 130)])
def test_interrupt_while_building_the_envs_records_the_session(tmp_path: Path, sig: str, status: int) -> None:
    proc = _run_until(tmp_path, sig, "build_eval_env")
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == status and len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr[-3000:]
    what = "terminated (SIGTERM)" if sig == "SIGTERM" else "interrupted"
    assert lines[0].startswith(f"{what} while building the envs, before training started: no model yet"), lines
    run = tmp_path / "run"
    meta = json.loads((run / "meta.json").read_text())
    assert meta["status"] == "interrupted" and not (run / "model.zip").exists()
    (session,) = meta["sessions"]
    assert (session["stopped_by"], session["env_steps"], session["stopped_while"]) == (sig, 0, "building the envs")
    with pytest.raises(ConfigError, match="nothing to resume"):
        train(resume=run)


def test_sigterm_once_the_model_exists_saves_it(tmp_path: Path) -> None:
    """SIGTERM after the model is built, before learn() (here: while its callbacks are made):
    model.zip at 0 env-steps, exit 143, and the run resumes."""
    proc = _run_until(tmp_path, "SIGTERM", "_callbacks")
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 143 and len(lines) == 1, proc.stderr[-3000:]
    assert lines[0].startswith("terminated (SIGTERM) at 0 env-steps: saving the model so far"), lines
    run = tmp_path / "run"
    meta = json.loads((run / "meta.json").read_text())
    assert meta["status"] == "interrupted" and meta["sessions"][0]["stopped_by"] == "SIGTERM"
    for f in ("model.zip", "model_card.json", "vecnormalize.npz"):
        assert (run / f).is_file(), f
    raw = _ppo(2 * ROLLOUT)
    raw["shimmy_env"]["eval"] = {"freq": None}
    (run / "config.yaml").write_text(yaml.safe_dump(raw))
    assert train(resume=run).num_timesteps == 2 * ROLLOUT


def test_interrupt_in_the_imitation_warm_start_saves_no_half_cloned_model(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    """Ctrl-C during behaviour cloning: the policy is half cloned, so nothing is saved (a resume
    would skip the warm start); the session is recorded and the result says interrupted."""
    import shimmy_env.train.pretrain as pretrain

    def interrupted(*args: Any, **kwargs: Any) -> Any:
        raise KeyboardInterrupt

    monkeypatch.setattr(pretrain, "behaviour_clone", interrupted)
    raw = _ppo()
    raw["shimmy_env"]["pretrain"] = {"controller": "onoff:threshold=0.02", "env_steps": 256, "epochs": 1,
                                     "batch_size": 128, "critic_env_steps": 256}
    run = tmp_path / "run"
    try:
        result = train(raw, run_dir=run)
    except KeyboardInterrupt:
        pytest.fail("the Ctrl-C left train() without a word on the run")
    assert result.status == "interrupted" and result.env_steps == 0
    assert not (run / "model.zip").exists()
    err = capsys.readouterr().err
    assert "interrupted while running the imitation warm start, before training started: no model yet" in err
    meta = json.loads((run / "meta.json").read_text())
    assert meta["status"] == "interrupted"
    assert meta["sessions"][0]["stopped_while"] == "running the imitation warm start"


@pytest.mark.usefixtures("default_sigterm")
def test_the_packaged_config_with_its_bounds_pull_resumes_with_the_same_updates(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The packaged ppo pulls the action mean into the box after every update
    (``bound_actions``): interrupted in its 4th update and resumed, it does the updates and
    evaluations of an uninterrupted run of the same config."""
    clean = tmp_path / "clean"
    train(copy.deepcopy(_ppo(bound_actions=True)), run_dir=clean)
    reference = _record(clean)
    assert reference[0] == BUDGET // ROLLOUT and reference[1] == [320, 640, 960, 1280], reference
    run = tmp_path / "run"
    _interrupt_in_update(monkeypatch, 4, "SIGINT")
    assert train(copy.deepcopy(_ppo(bound_actions=True)), run_dir=run).status == "interrupted"
    monkeypatch.undo()
    assert PPO.load(str(run / "model.zip"), device="cpu")._n_updates == 3
    assert train(resume=run).status == "completed"
    assert _record(run) == reference
