"""Training budgets and bounded config files, refused before anything is built (issue #26, item 5):
``n_timesteps``, ``n_envs``, the memory of the buffers (:func:`shimmy_env.limits.train_cost`),
``normalize`` kwargs the model card would refuse, YAML aliases, deep nesting, oversized files and
paths the system refuses; ``--no-limits`` and strict numbers on ``train``'s command line."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("stable_baselines3")

from shimmy_env import limits  # noqa: E402
from shimmy_env.train import cli as train_cli  # noqa: E402
from shimmy_env.train.config import ConfigError, load, validate, with_overrides  # noqa: E402
from shimmy_env.train.config_file import read_config  # noqa: E402

SEC = "NLGShimmy-v0"
GIB = 2.0**30


@pytest.fixture()
def ppo() -> dict[str, Any]:
    """The packaged ppo config, resolved, as a dict, without its frame stack (the buffer sizes
    below are of one 7-float observation; the frame-stack test adds one)."""
    raw = copy.deepcopy(read_config("ppo")[1])
    raw[SEC].pop("frame_stack")
    return raw


@pytest.fixture()
def sixteen_gib(monkeypatch: pytest.MonkeyPatch) -> None:
    """A machine with 16 GiB available (the memory checks do not depend on the test host)."""
    monkeypatch.setattr(limits, "available_memory", lambda: 16 * GIB)


def _with(raw: dict[str, Any], **hp: Any) -> dict[str, Any]:
    out = copy.deepcopy(raw)
    out[SEC].update(hp)
    return out


# ------------------------------------------------------------------------------ budgets
@pytest.mark.parametrize("key,value", [("n_timesteps", 1.0e308), ("n_timesteps", 10**10 + 1), ("n_envs", 1e7),
                                       ("n_envs", 100_001)])
def test_step_and_env_counts_past_the_limit_are_refused(ppo: dict, key: str, value: float, sixteen_gib: None) -> None:
    with pytest.raises(ConfigError, match=rf"{SEC}\.{key} = .* is past the limit .*--no-limits"):
        validate(_with(ppo, **{key: value}), "t.yaml")


def test_limits_at_the_bound_pass(ppo: dict, sixteen_gib: None) -> None:
    cfg = validate(_with(ppo, n_timesteps=limits.MAX_TRAIN_TIMESTEPS), "t.yaml")
    assert cfg.hyperparams["n_timesteps"] == limits.MAX_TRAIN_TIMESTEPS


def test_rollout_buffer_past_the_memory_is_refused_naming_n_steps(ppo: dict, sixteen_gib: None) -> None:
    # n_steps 1e7 failed after the env was built with "MemoryError: ... 8.34 GiB"
    with pytest.raises(ConfigError, match=r"n_steps = 10000000 x n_envs = 32: the rollout buffer\) needs about "
                                          r"[0-9.]+ GiB of memory; this machine has 12.8 GiB"):
        validate(_with(ppo, n_steps=10_000_000, batch_size=320), "t.yaml")


def test_frame_stack_multiplies_the_buffer(ppo: dict, sixteen_gib: None) -> None:
    raw = _with(ppo, n_steps=262_144, batch_size=256)
    validate(raw, "t.yaml")  # 7 float32 x 262144 x 32 fits
    with pytest.raises(ConfigError, match=r"rollout buffer \(frame_stack = 64\)"):
        validate(_with(raw, frame_stack=64), "t.yaml")


def test_replay_buffer_past_the_memory_is_refused(sixteen_gib: None) -> None:
    raw = copy.deepcopy(read_config("sac")[1])
    raw[SEC]["buffer_size"] = 10**10
    with pytest.raises(ConfigError, match=r"buffer_size = 10000000000: the replay buffer"):
        validate(raw, "t.yaml")


def test_no_limits_context_skips_the_budget_checks(ppo: dict, sixteen_gib: None) -> None:
    raw = _with(ppo, n_envs=10**7, n_timesteps=10**12)
    with limits.disabled():
        assert validate(raw, "t.yaml").hyperparams["n_envs"] == 10**7
    with pytest.raises(ConfigError, match="n_timesteps"):  # the context ends with the block
        validate(raw, "t.yaml")


def test_override_past_the_limit_is_refused(ppo: dict) -> None:
    cfg = validate(ppo, "t.yaml")
    with pytest.raises(ConfigError, match=r"--n-timesteps = 100000000000 is past the limit"):
        with_overrides(cfg, n_timesteps=10**11)
    assert with_overrides(cfg, n_timesteps=10**10).hyperparams["n_timesteps"] == 10**10


def test_train_cost_counts_the_rollout_buffer() -> None:
    c = limits.train_cost(n_envs=4, obs_size=7, frame_stack=2, n_steps=1000, batch_size=10, sec="S")
    obs = 7 * 2 * 4
    expected = (4 * (4096 + 3 * obs) + 2 * 1000 * 4 * (obs + 4 * 7) + 10 * (obs + 16_384))
    assert c.memory_bytes == expected
    assert "S.n_steps = 1000 x n_envs = 4: the rollout buffer (frame_stack = 2)" in c.what
    lstm = limits.train_cost(n_envs=4, obs_size=7, n_steps=100, lstm_hidden=256)
    plain = limits.train_cost(n_envs=4, obs_size=7, n_steps=100)
    assert lstm.memory_bytes - plain.memory_bytes == 2 * 100 * 4 * 16 * 256


# ------------------------------------------------------------------------------ normalize
@pytest.mark.parametrize("norm,key", [
    ("{'clip_obs': -5}", "clip_obs"), ("{'clip_obs': 0}", "clip_obs"), ("{'epsilon': 0.0}", "epsilon"),
    ("{'clip_obs': float('nan')}", "normalize"), ("{'norm_obs': 1}", "norm_obs"),
    ("{'norm_reward': 'yes'}", "norm_reward"),
    ("{'clip_reward': -1}", "clip_reward"), ("{'gamma': 2.0}", "gamma"), ("{'training': 0}", "training"),
    ("{'norm_obs_keys': ['a']}", "norm_obs_keys"),
])
def test_normalize_kwargs_the_model_card_would_refuse(ppo: dict, norm: str, key: str) -> None:
    # clip_obs = -5 trained fully, then failed writing the model card (ModelCardError)
    with pytest.raises(ConfigError, match=key):
        validate(_with(ppo, normalize=norm), "t.yaml")


def test_valid_normalize_kwargs_pass(ppo: dict) -> None:
    cfg = validate(_with(ppo, normalize="{'norm_obs': True, 'norm_reward': False, 'clip_obs': 5.0}"), "t.yaml")
    assert "clip_obs" in cfg.hyperparams["normalize"]


# ------------------------------------------------------------------------------ bounded YAML
def _bomb(levels: int = 9) -> str:
    lines = ["  policy_kwargs:", "    a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    for i in range(1, levels):
        lines.append(f"    a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return "base: ppo\nNLGShimmy-v0:\n" + "\n".join(lines) + "\n"


def _deep_block(depth: int) -> str:
    text, indent = "base: ppo\nNLGShimmy-v0:\n", "  "
    for i in range(depth):
        text += f"{indent}k{i}:\n"
        indent += "  "
    return text + f"{indent}1\n"


@pytest.mark.parametrize("name,text,needle", [
    ("bomb", _bomb(), "alias *a0"),
    ("alias", "base: ppo\nNLGShimmy-v0:\n  env_kwargs: &e {}\n  policy_kwargs: *e\n", "alias *e"),
    ("merge-key", "x: &d {gamma: 0.9}\nNLGShimmy-v0:\n  <<: *d\n", "alias *d"),
    ("deep-flow", "NLGShimmy-v0:\n  env_kwargs: " + "[" * 20_000 + "]" * 20_000 + "\n", "nested more than 100"),
    ("deep-block", _deep_block(300), "nested more than 100"),
    ("many-nodes", "NLGShimmy-v0:\n  x: [" + ", ".join(["1"] * 20_000) + "]\n", "more than 10000 values"),
])
def test_config_yaml_bounded(tmp_path: Path, name: str, text: str, needle: str) -> None:
    f = tmp_path / f"{name}.yaml"
    f.write_text(text)
    # refused while parsing, at the first alias / the 101st level / the 10001st value: before the
    # config's later deep copies expand a bomb (on main it reached a MemoryError after 29 s)
    with pytest.raises(ConfigError, match=r"invalid YAML at line \d+") as exc:
        load(f)
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def test_config_file_too_large(tmp_path: Path) -> None:
    f = tmp_path / "big.yaml"
    f.write_text("base: ppo\n" + "#" * (limits.MAX_CONFIG_BYTES + 1) + "\n")
    with pytest.raises(ConfigError, match="more than a config file may hold"):
        load(f)


def test_nesting_inside_a_python_literal_string(ppo: dict) -> None:
    with pytest.raises(ConfigError, match="nests brackets more than 100 deep"):
        validate(_with(ppo, policy_kwargs="dict(net_arch=" + "[" * 150 + "]" * 150 + ")"), "t.yaml")


def test_overlong_config_path_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match=r"\(5005 characters\)': cannot read \(File name too long\)"):
        load("a" * 5000 + ".yaml")


def test_anchor_without_alias_still_reads(tmp_path: Path) -> None:
    f = tmp_path / "anchor.yaml"
    f.write_text("base: ppo\nNLGShimmy-v0:\n  gamma: &g 0.97\n")
    assert load(f).hyperparams["gamma"] == 0.97


# ------------------------------------------------------------------------------ command line
@pytest.mark.parametrize("argv,needle", [
    (["--n-timesteps", "1_000"], "--n-timesteps"), (["--seed", "1_0"], "--seed"),
    (["--n-timesteps", "\uff11\uff10"], "--n-timesteps"), (["--n-timesteps", "1e3"], "--n-timesteps"),
])
def test_train_cli_numbers_are_strict(argv: list[str], needle: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        train_cli.main(["--config", "ppo", *argv])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and len(err.splitlines()) == 1 and needle in err, err


def test_train_cli_budget_is_exit_2_and_no_limits_passes(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    f = tmp_path / "envs.yaml"
    f.write_text("base: ppo\nNLGShimmy-v0:\n  n_envs: 10000000\n")
    assert train_cli.main(["--config", str(f), "--run-dir", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "n_envs = 10000000 is past the limit" in err, err
    assert not (tmp_path / "r").exists()
    seen: list[bool] = []

    def fake_train(config: Any, **kw: Any) -> Any:  # stands for core.train: the limits are off inside it
        seen.append(limits.enabled())
        raise KeyboardInterrupt

    monkeypatch.setattr("shimmy_env.train.core.train", fake_train)
    assert train_cli.main(["--config", str(f), "--no-limits"]) == 130
    assert train_cli.main(["--config", str(f)]) == 130
    assert seen == [False, True]
