"""Faults during training lose nothing (issue #26, signals): SIGTERM saves as Ctrl-C does and
exits 143 with one line; resume passes over a torn newest checkpoint and refuses one whose
normalisation file is missing."""

from __future__ import annotations

import copy
import json
import os
import shutil
import signal
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import yaml

pytest.importorskip("stable_baselines3")

from shimmy_env.resources import config_dir  # noqa: E402
from shimmy_env.train import train  # noqa: E402
from shimmy_env.train.config import ConfigError  # noqa: E402
from shimmy_env.train.resume import resume_point, torn_file  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def _raw(n_timesteps: int, checkpoint_freq: int | None, progress: bool = False) -> dict:
    """The packaged ppo config (normalising) as a tiny run: rollouts of 2 x 64 = 128 env-steps."""
    raw = yaml.safe_load((config_dir() / "ppo.yaml").read_text())
    raw["NLGShimmy-v0"].update(n_timesteps=n_timesteps, n_envs=2, n_steps=64, batch_size=64, n_epochs=1,
                               policy_kwargs="dict(net_arch=[16], log_std_init=-1.0)")
    s = raw["shimmy_env"]
    s.update(checkpoint_freq=checkpoint_freq, progress_bar=progress, max_episode_steps=200, max_wall_time_s=0.0)
    s["eval"] = {"freq": None}
    return raw


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
            "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}


# ---------------------------------------------------------------------------- SIGTERM
def test_sigterm_saves_the_run_and_exits_143(tmp_path: Path) -> None:
    conf = tmp_path / "long.yaml"
    conf.write_text(yaml.safe_dump(_raw(10**7, None, progress=True)))
    run = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "shimmy_env", "train", "--config", str(conf), "--run-dir", str(run)],
                            env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr is not None
        before = []
        for line in proc.stderr:  # the first progress line: model.learn is running
            before.append(line)
            if line.startswith("[train] "):
                break
        else:
            pytest.fail(f"training never started: {''.join(before)[-2000:]}")
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=240)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 143, (proc.returncode, err[-2000:])
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("[train] ")]
    assert len(lines) == 1 and lines[0].startswith("terminated (SIGTERM) at ") and "--resume" in lines[0], err
    assert "Traceback" not in err and out == ""
    for f in ("model.zip", "model_card.json", "vecnormalize.npz", "config.yaml"):
        assert (run / f).is_file(), f
    meta = json.loads((run / "meta.json").read_text())
    assert meta["status"] == "interrupted" and len(meta["sessions"]) == 1
    session = meta["sessions"][0]
    # saved at its last finished update: whole rollouts of 2 x 64 env-steps (maybe none yet)
    assert session["stopped_by"] == "SIGTERM" and session["env_steps"] == meta["num_timesteps"]
    assert meta["num_timesteps"] % 128 == 0
    # and the run resumes from what was saved
    done = meta["num_timesteps"]
    raw = _raw(10**7, None)
    (run / "config.yaml").write_text(yaml.safe_dump(raw))  # progress off for the resumed session
    result = train(resume=run, n_timesteps=done + 128)
    assert result.status == "completed" and result.num_timesteps >= done + 128
    meta = json.loads((run / "meta.json").read_text())
    assert [s["started_from_steps"] for s in meta["sessions"]] == [0, done]


def test_sigterm_handler_is_restored_after_train(tmp_path: Path) -> None:
    # from the default handler (an earlier in-process ray.init leaves Ray's own, which train keeps)
    old = signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        train(copy.deepcopy(_raw(128, None)), run_dir=tmp_path / "run")
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    finally:
        signal.signal(signal.SIGTERM, old)


# ---------------------------------------------------------------------------- resume
@pytest.fixture(scope="module")
def checkpointed_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run with checkpoints at 128, 256 and 384 env-steps, made to look killed before its end
    (no model.zip, status running)."""
    run = tmp_path_factory.mktemp("ckpt") / "run"
    train(copy.deepcopy(_raw(384, 128)), run_dir=run)
    assert {p.name for p in (run / "checkpoints").glob("ckpt_*_steps.zip")} == {
        f"ckpt_{n}_steps.zip" for n in (128, 256, 384)}
    (run / "model.zip").unlink()
    meta = json.loads((run / "meta.json").read_text())
    meta.update(status="running")
    (run / "meta.json").write_text(json.dumps(meta))
    return run


def _copy(run: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "run"
    shutil.copytree(run, dst)
    return dst


def test_resume_passes_over_a_truncated_newest_checkpoint(checkpointed_run: Path, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    run = _copy(checkpointed_run, tmp_path)
    newest = run / "checkpoints" / "ckpt_384_steps.zip"
    data = newest.read_bytes()
    newest.write_bytes(data[: len(data) // 2])  # killed while writing it
    assert torn_file(newest) is not None
    result = train(resume=run, n_timesteps=512)
    assert result.status == "completed" and result.num_timesteps == 512
    err = capsys.readouterr().err
    assert "passing over the torn checkpoint ckpt_384_steps.zip" in err
    # ckpt_256 was taken on the last env step of the 2nd rollout, before its update: it continues
    # from the update before (128 env-steps) and collects that rollout again
    assert "from ckpt_256_steps.zip (128 steps: its last finished update; the file counts 256)" in err
    meta = json.loads((run / "meta.json").read_text())
    assert meta["sessions"][-1]["started_from_steps"] == 128


def test_resume_refuses_a_checkpoint_without_its_normalisation(checkpointed_run: Path, tmp_path: Path) -> None:
    run = _copy(checkpointed_run, tmp_path)
    (run / "checkpoints" / "ckpt_vecnormalize_384_steps.pkl").unlink()
    with pytest.raises(ConfigError, match=r"ckpt_384_steps\.zip has no normalisation file .*restart the statistics"):
        train(resume=run, n_timesteps=512)
    # the console: one line, status 2
    proc = subprocess.run([sys.executable, "-m", "shimmy_env", "train", "--resume", str(run), "--n-timesteps", "512"],
                          env=_env(), capture_output=True, text=True, timeout=300)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and "no normalisation file" in lines[0], proc.stderr


def _fake_zip(path: Path, entries: tuple[str, ...] = ("data", "policy.pth")) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w") as z:
        for e in entries:
            z.writestr(e, "x" * 100)
    return path


def test_resume_point_rules(tmp_path: Path) -> None:
    ck = tmp_path / "checkpoints"
    ckpts = [(_fake_zip(ck / f"ckpt_{n}_steps.zip"), n) for n in (300, 200, 100)]
    pkl = {n: ck / f"ckpt_vecnormalize_{n}_steps.pkl" for n in (300, 200, 100)}
    for p in pkl.values():
        p.write_bytes(b"\x80\x05K\x01.")  # a whole (tiny) pickle: ends with STOP
    vn = lambda c: pkl[c[1]] if pkl[c[1]].exists() else None  # noqa: E731
    rb = lambda c: None  # noqa: E731
    meta = {"status": "running", "num_timesteps": 0}
    assert resume_point(tmp_path, meta, ckpts, vn, rb, 1000, normalizes=True).steps == 300
    pkl[300].write_bytes(b"\x80\x05K")  # cut short: passed over
    point = resume_point(tmp_path, meta, ckpts, vn, rb, 1000, normalizes=True)
    assert point.steps == 200 and [p.name for p, _ in point.skipped] == ["ckpt_300_steps.zip"]
    _fake_zip(ck / "ckpt_200_steps.zip", ("data",))  # a zip without its weights
    assert resume_point(tmp_path, meta, ckpts, vn, rb, 1000, normalizes=True).steps == 100
    pkl[100].unlink()
    with pytest.raises(ConfigError, match="ckpt_100_steps.zip has no normalisation file"):
        resume_point(tmp_path, meta, ckpts, vn, rb, 1000, normalizes=True)
    assert resume_point(tmp_path, meta, ckpts, vn, rb, 1000, normalizes=False).steps == 100
    ckpts[2][0].write_bytes(b"PK\x03\x04 torn")
    with pytest.raises(ConfigError, match="nothing to resume .*passed over ckpt_300_steps.zip"):
        resume_point(tmp_path, meta, ckpts, vn, rb, 1000, normalizes=False)
    # the final model.zip of an interrupted run, with and without its vecnormalize.npz
    _fake_zip(tmp_path / "model.zip")
    meta = {"status": "interrupted", "num_timesteps": 350}
    with pytest.raises(ConfigError, match="model.zip has no vecnormalize.npz"):
        resume_point(tmp_path, meta, ckpts, vn, rb, 1000, normalizes=True)
    (tmp_path / "vecnormalize.npz").write_bytes(b"")
    point = resume_point(tmp_path, meta, ckpts, vn, rb, 1000, normalizes=True)
    assert point.from_final_model and point.steps == 350
