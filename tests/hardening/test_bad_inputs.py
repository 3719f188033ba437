"""Bad-input corpus of issue #14: every case exits with the contract's status (2 bad argument,
1 runtime failure) and exactly one line on stderr, no traceback.

The command-line cases run ``shimmy_env.cli.main.main`` in-process; the training cases fail
in config validation, before any SB3 model is built.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from shimmy_env.cli.main import main
from shimmy_env.resources import policy_dir

ROOT = Path(__file__).resolve().parents[2]
POLICY = policy_dir() / "ppo_default"


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(argv)
    err = capsys.readouterr().err
    return code, err


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


# ----------------------------------------------------------------------------- command line
CLI_CASES: list[tuple[str, list[str], int, str]] = [
    # item 3: huge inputs refused before allocating, naming the value and the limit
    ("simulate-dtau-tiny", ["simulate", "--speed", "100", "--dtau", "1e-12"], 2, "work budget"),
    ("simulate-dtau-denormal", ["simulate", "--speed", "100", "--dtau", "5e-324"], 2, "dtau must be >= 1e-12"),
    ("sweep-dtau-denormal", ["sweep", "--speeds", "100", "--dtau", "1e-310", "--out", "{tmp}/sw"], 2, "dtau"),
    ("evaluate-dtau-denormal", ["evaluate", "--env-kwargs", '{"dtau": 1e-310}', "--out", "{tmp}/ev"], 2, "dtau"),
    ("simulate-t-end-huge", ["simulate", "--speed", "100", "--t-end", "1e9"], 2, "memory"),
    ("sweep-t-end-huge", ["sweep", "--speeds", "10:100:10", "--t-end", "1e9", "--out", "{tmp}/sw"], 2, "memory"),
    ("sweep-1e9-runs", ["sweep", "--speeds", "0:999:1", "--free-play", "0:0.999:0.001", "--c-sh", "0:999:1",
                        "--out", "{tmp}/sw"], 2, "1000000000 runs"),
    ("evaluate-control-period-tiny", ["evaluate", "--control-period", "1e-9", "--out", "{tmp}/ev"], 2,
     "work budget"),
    ("evaluate-1e7-episodes", ["evaluate", "--speeds", "0:9999:1", "--free-play", "1e-4:0.1:1e-4",
                               "--out", "{tmp}/ev"], 2, "episodes"),
    ("scheduled-margin-huge", ["evaluate", "--controllers", "scheduled:margin=1e9", "--out", "{tmp}/ev"], 2,
     "margin"),
    # item 3: NLGParams physical ranges
    ("param-omega-huge", ["critical-speed", "--param", "Omega=1e200"], 2, "NLGParams.Omega"),
    ("param-m-tiny", ["critical-speed", "--param", "m=1e-300"], 2, "NLGParams.m"),
    ("param-m-huge", ["simulate", "--speed", "100", "--param", "m=1e300"], 2, "NLGParams.m"),
    # item 4: evaluate
    ("evaluate-env-kwargs-bogus", ["evaluate", "--env-kwargs", '{"bogus": 1}', "--out", "{tmp}/ev"], 2, "bogus"),
    ("evaluate-env-kwargs-render", ["evaluate", "--env-kwargs", '{"render_mode": "human"}', "--out", "{tmp}/ev"],
     2, "render_mode"),
    ("evaluate-env-kwargs-value", ["evaluate", "--env-kwargs", '{"c_max": -1}', "--out", "{tmp}/ev"], 2, "c_max"),
    ("evaluate-seed-1e30", ["evaluate", "--seed", "1e30", "--out", "{tmp}/ev"], 2, "seed"),
    ("evaluate-seed-bigint", ["evaluate", "--seed", "1" + "0" * 30, "--out", "{tmp}/ev"], 2, "seed"),
    # item 5
    ("critical-speed-c-sh-huge", ["critical-speed", "--c-sh", "1e300"], 2, "C_Sh"),
    ("evaluate-c-max-denormal", ["evaluate", "--env-kwargs", '{"c_max": 1e-310}', "--out", "{tmp}/ev"], 2,
     "c_max"),
    # item 6
    ("missing-model", ["evaluate", "--controllers", "{tmp}/nope/model.zip", "--out", "{tmp}/ev"], 2,
     "does not exist"),
    ("plot-into-directory", ["simulate", "--speed", "100", "--t-end", "2", "--plot", "{tmp}"], 2, "directory"),
    # item 7: an unwritable --out is refused before anything is computed
    ("evaluate-out-is-a-file", ["evaluate", "--controllers", "passive:50", "--out", "{tmp}/afile"], 2,
     "cannot write"),
    ("sweep-out-is-a-file", ["sweep", "--speeds", "100", "--t-end", "1", "--out", "{tmp}/afile"], 2,
     "cannot write"),
]


@pytest.mark.parametrize("argv,status,needle", [c[1:] for c in CLI_CASES], ids=[c[0] for c in CLI_CASES])
def test_cli_bad_input(argv: list[str], status: int, needle: str, tmp_path: Path,
                       capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "afile").write_text("x")
    code, err = _run([a.replace("{tmp}", str(tmp_path)) for a in argv], capsys)
    line = _one_line(err)
    assert code == status, line
    assert needle in line, line


# ----------------------------------------------------------------------------- saved models
def _model_dir(tmp_path: Path, card: bool = True) -> Path:
    d = tmp_path / "model"
    d.mkdir()
    shutil.copy(POLICY / "model.zip", d / "model.zip")
    if card:
        shutil.copy(POLICY / "model_card.json", d / "model_card.json")
        shutil.copy(POLICY / "vecnormalize.npz", d / "vecnormalize.npz")
    return d


class _Payload:
    """Unpickling this writes a marker file (what a crafted vecnormalize.pkl could do)."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self) -> Any:
        return (Path.write_text, (Path(self.marker), "pwned"))


def test_crafted_pickle_beside_model_runs_no_code(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import pickle

    d = _model_dir(tmp_path, card=False)
    marker = tmp_path / "marker"
    (d / "vecnormalize.pkl").write_bytes(pickle.dumps(_Payload(str(marker))))
    code, err = _run(["evaluate", "--controllers", str(d / "model.zip"), "--out", str(tmp_path / "ev")], capsys)
    line = _one_line(err)
    assert code == 2 and not marker.exists(), line
    assert "pickle" in line and "trust_pickle" in line, line


@pytest.mark.parametrize("what", ["zip", "npz", "other-env-npz"])
def test_corrupt_model_files(what: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = _model_dir(tmp_path)
    if what == "zip":
        (d / "model.zip").write_bytes(b"not a zip at all")
    elif what == "npz":
        (d / "vecnormalize.npz").write_bytes(b"garbage")
    else:  # statistics of another env (3 observations)
        with np.load(d / "vecnormalize.npz") as z:
            stats = {k: z[k] for k in z.files}
        stats["obs_mean"], stats["obs_var"] = np.zeros(3), np.ones(3)
        np.savez(d / "vecnormalize.npz", **stats)
    code, err = _run(["evaluate", "--controllers", str(d / "model.zip"), "--no-progress",
                      "--out", str(tmp_path / "ev")], capsys)
    line = _one_line(err)
    assert code == 2, line
    assert "broadcast" not in line and str(d) in line, line


# ----------------------------------------------------------------------------- training
pytest.importorskip("stable_baselines3")

from shimmy_env import ENV_ID  # noqa: E402
from shimmy_env.resources import config_path  # noqa: E402


def _tiny() -> dict[str, Any]:
    raw = yaml.safe_load(config_path("ppo").read_text())
    raw[ENV_ID].update(n_timesteps=256, n_envs=2, n_steps=64, batch_size=64, n_epochs=1)
    raw["shimmy_env"].update(checkpoint_freq=128, progress_bar=False, max_episode_steps=100, max_wall_time_s=0.0)
    raw["shimmy_env"]["eval"] = {"freq": 128, "speeds_kmh": [150.0], "free_plays_rad": [1.0e-3], "ic_scales": [1.0]}
    return raw


def _hp(**kw: Any) -> Any:
    def edit(raw: dict[str, Any]) -> None:
        raw[ENV_ID].update(kw)
    return edit


def _se(**kw: Any) -> Any:
    def edit(raw: dict[str, Any]) -> None:
        raw["shimmy_env"].update(kw)
    return edit


def _ev(**kw: Any) -> Any:
    def edit(raw: dict[str, Any]) -> None:
        raw["shimmy_env"]["eval"].update(kw)
    return edit


def _envkw(**kw: Any) -> Any:
    def edit(raw: dict[str, Any]) -> None:
        raw[ENV_ID].setdefault("env_kwargs", {}).update(kw)
    return edit


TRAIN_CONFIG_CASES: list[tuple[str, Any, str]] = [
    ("batch-size-0", _hp(batch_size=0), "batch_size"),
    ("n-timesteps-inf", _hp(n_timesteps=float("inf")), "n_timesteps"),
    ("n-timesteps-nan", _hp(n_timesteps=float("nan")), "n_timesteps"),
    ("policy-kwargs-expression", _hp(policy_kwargs="dict(a=1)+dict(b=2)"), "policy_kwargs"),
    ("policy-kwargs-unknown", _hp(policy_kwargs="dict(a=1)"), "policy_kwargs.a"),
    ("env-kwargs-bad-value", _envkw(c_max=-1.0), "c_max"),
    ("env-kwargs-c-max-denormal", _envkw(c_max=1e-310), "c_max"),
    ("max-episode-steps-0", _se(max_episode_steps=0), "max_episode_steps"),
    ("learning-rate-abc", _hp(learning_rate="abc"), "learning_rate"),
    ("eval-speed-negative", _ev(speeds_kmh=[-5.0]), "speeds_kmh"),
    ("policy-foo", _hp(policy="FooPolicy"), "FooPolicy"),
    ("checkpoint-freq-0", _se(checkpoint_freq=0), "checkpoint_freq"),
    ("eval-freq-0", _ev(freq=0), "eval.freq"),
    ("seed-negative", _se(seed=-1), "seed"),
]


def _write(tmp_path: Path, raw: Any, name: str = "cfg.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(raw, sort_keys=False))
    return p


@pytest.fixture
def no_model(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail loudly if a training case gets as far as building envs (validation must refuse it)."""
    import shimmy_env.train.core as core

    def boom(*a: Any, **k: Any) -> Any:
        raise AssertionError("validation let a bad config through to the env / model build")

    monkeypatch.setattr(core, "build_train_env", boom)


@pytest.mark.parametrize("edit,needle", [c[1:] for c in TRAIN_CONFIG_CASES], ids=[c[0] for c in TRAIN_CONFIG_CASES])
def test_train_bad_config(edit: Any, needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                          no_model: None) -> None:
    raw = _tiny()
    edit(raw)
    cfg = _write(tmp_path, raw)
    code, err = _run(["train", "--config", str(cfg), "--run-dir", str(tmp_path / "run")], capsys)
    line = _one_line(err)
    assert code == 2, line
    assert needle in line, line


TRAIN_FILE_CASES: list[tuple[str, bytes, str]] = [
    ("malformed", b"NLGShimmy-v0: {n_timesteps: [1\n", "invalid YAML"),
    ("binary", bytes(range(256)) * 4, "YAML"),
    ("python-tag", b"NLGShimmy-v0: !!python/object/apply:os.system ['touch /tmp/x']\n", "invalid YAML"),
]


@pytest.mark.parametrize("content,needle", [c[1:] for c in TRAIN_FILE_CASES], ids=[c[0] for c in TRAIN_FILE_CASES])
def test_train_bad_yaml(content: bytes, needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                        no_model: None) -> None:
    cfg = tmp_path / "cfg.yaml"
    cfg.write_bytes(content)
    code, err = _run(["train", "--config", str(cfg), "--run-dir", str(tmp_path / "run")], capsys)
    line = _one_line(err)
    assert code == 2 and needle in line, line


TRAIN_ARG_CASES: list[tuple[str, list[str], str]] = [
    ("seed-negative", ["--seed", "-1"], "--seed"),
    ("n-timesteps-0", ["--n-timesteps", "0"], "--n-timesteps"),
    ("n-timesteps-negative", ["--n-timesteps", "-5"], "--n-timesteps"),
    ("run-dir-is-a-file", ["--run-dir", "{tmp}/afile"], "--run-dir"),
    ("run-dir-unwritable", ["--run-dir", "/proc/shimmy_env_run"], "--run-dir"),
]


@pytest.mark.parametrize("extra,needle", [c[1:] for c in TRAIN_ARG_CASES], ids=[c[0] for c in TRAIN_ARG_CASES])
def test_train_bad_arguments(extra: list[str], needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                             no_model: None) -> None:
    (tmp_path / "afile").write_text("x")
    cfg = _write(tmp_path, _tiny())
    argv = ["train", "--config", str(cfg), *[a.replace("{tmp}", str(tmp_path)) for a in extra]]
    if "--run-dir" not in extra:
        argv += ["--run-dir", str(tmp_path / "run")]
    code, err = _run(argv, capsys)
    line = _one_line(err)
    assert code == 2 and needle in line, line


def _fake_run(tmp_path: Path, meta: dict[str, Any] | None, model: bool) -> Path:
    run = tmp_path / "run"
    run.mkdir()
    _write(run, _tiny(), "config.yaml")
    if meta is not None:
        (run / "meta.json").write_text(json.dumps({"sessions": [], **meta}))
    if model:
        (run / "model.zip").write_bytes(b"stand-in")
    return run


RESUME_CASES: list[tuple[str, dict[str, Any] | None, bool, list[str], str]] = [
    ("no-meta", None, True, [], "meta.json"),
    ("completed", {"status": "completed", "num_timesteps": 256}, True, [], "complete at 256"),
    ("completed-not-more", {"status": "completed", "num_timesteps": 256}, True, ["--n-timesteps", "200"],
     "complete at 256"),
    ("nothing-to-resume", {"status": "running", "num_timesteps": 0}, False, [], "nothing to resume"),
]


@pytest.mark.parametrize("meta,model,extra,needle", [c[1:] for c in RESUME_CASES], ids=[c[0] for c in RESUME_CASES])
def test_train_resume_refusals(meta: dict[str, Any] | None, model: bool, extra: list[str], needle: str,
                               tmp_path: Path, capsys: pytest.CaptureFixture[str], no_model: None) -> None:
    run = _fake_run(tmp_path, meta, model)
    code, err = _run(["train", "--resume", str(run), *extra], capsys)
    line = _one_line(err)
    assert code == 2 and needle in line, line


def test_standalone_train_parser_errors_are_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    from shimmy_env.train.cli import main as train_main

    with pytest.raises(SystemExit) as e:
        train_main(["--config", "ppo", "--seed", "-1"])
    assert e.value.code == 2
    _one_line(capsys.readouterr().err)


def test_python_m_entry_point_is_one_line() -> None:
    import os
    import subprocess

    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-m", "shimmy_env", "critical-speed", "--param", "m=1e300"],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 2
    _one_line(proc.stderr)
