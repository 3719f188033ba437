"""Every config of the repository (``configs/`` and the studies' ``studies/*/configs/``) is a
valid strict config; the reader's ``base:`` deltas and its refusal of duplicate keys."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

from shimmy_env.resources import CONFIG_NAMES, config_path  # noqa: E402
from shimmy_env.train.config import ConfigError, load, merge  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = sorted([*(ROOT / "configs").rglob("*.yaml"), *(ROOT / "studies").glob("*/configs/*.yaml")])


def test_there_are_repo_configs() -> None:
    assert len(CONFIGS) >= 56
    assert not (ROOT / "configs" / "realistic_ablation").exists()  # the ablation is a study's


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: str(p.relative_to(ROOT)))
def test_repo_config_loads(path: Path) -> None:
    if "lstm" in path.name:
        pytest.importorskip("sb3_contrib")
    cfg = load(path)
    hp, pre = cfg.hyperparams, cfg.settings.pretrain
    rollout = int(hp.get("n_steps", 1)) * int(hp["n_envs"])
    # a full budget, or a warm start only: every PPO rollout starts with the actor frozen
    assert hp["n_timesteps"] >= 1_000_000 or (
        pre.controller is not None and pre.critic_env_steps > hp["n_timesteps"] - rollout)
    # every repository config is a delta over a packaged config, and names its base in the header
    text = path.read_text()
    base = next(line.split(":", 1)[1].strip() for line in text.splitlines() if line.startswith("base:"))
    assert base in CONFIG_NAMES and f"packaged {base} config" in text
    assert cfg.name == path.stem


def _write(tmp_path: Path, text: str, name: str = "c.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_base_merges_nested_mappings_and_replaces_the_rest(tmp_path: Path) -> None:
    base = load("ppo_realistic")
    cfg = load(_write(tmp_path, """\
base: ppo_realistic
NLGShimmy-v0:
  gamma: 0.99
  env_kwargs:
    reward: {effort: 1.0}
    speed_range_kmh: [20.0, 300.0]
shimmy_env:
  pretrain: {target_scale: 1.0}
"""))
    hp, bhp = cfg.hyperparams, base.hyperparams
    assert hp["gamma"] == 0.99 and bhp["gamma"] == 0.998
    # a nested mapping merges key by key: the base's other reward terms and env kwargs stay
    assert hp["env_kwargs"]["reward"] == {**bhp["env_kwargs"]["reward"], "effort": 1.0}
    assert hp["env_kwargs"]["sensor_noise"] == bhp["env_kwargs"]["sensor_noise"]
    # a list replaces the base's list
    assert hp["env_kwargs"]["speed_range_kmh"] == [20.0, 300.0]
    assert {k: v for k, v in hp.items() if k not in ("gamma", "env_kwargs")} == \
        {k: v for k, v in bhp.items() if k not in ("gamma", "env_kwargs")}
    assert cfg.settings.pretrain.target_scale == 1.0
    assert cfg.settings.pretrain.controller == base.settings.pretrain.controller
    assert cfg.settings.pretrain.critic_env_steps == base.settings.pretrain.critic_env_steps
    assert cfg.name == "c"
    # only base: the packaged config itself
    same = load(_write(tmp_path, "base: ppo\n", "same.yaml"))
    ppo = load("ppo")
    assert same.hyperparams == ppo.hyperparams and same.settings == ppo.settings


def test_merge_rule() -> None:
    base = {"a": {"b": 1, "c": [1, 2]}, "d": 1, "e": {"f": 1}}
    delta = {"a": {"c": [3]}, "d": {"x": 1}, "e": None, "g": 2}
    assert merge(base, delta) == {"a": {"b": 1, "c": [3]}, "d": {"x": 1}, "e": None, "g": 2}
    assert base == {"a": {"b": 1, "c": [1, 2]}, "d": 1, "e": {"f": 1}}  # not modified


def test_a_delta_is_as_strict_as_a_full_config(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="unknown key NLGShimmy-v0.env_kwargs.no_such_kwarg"):
        load(_write(tmp_path, "base: ppo\nNLGShimmy-v0:\n  env_kwargs:\n    no_such_kwarg: 1\n"))
    with pytest.raises(ConfigError, match="shimmy_env.nope"):
        load(_write(tmp_path, "base: ppo\nshimmy_env:\n  nope: 1\n"))


@pytest.mark.parametrize("base", ["nope", "studies/v0_seeds/configs/ppo_v7.yaml", "1", "[ppo]"])
def test_base_must_be_a_packaged_config_name(tmp_path: Path, base: str) -> None:
    with pytest.raises(ConfigError, match="is not a packaged config name; allowed: .*'ppo_realistic'"):
        load(_write(tmp_path, f"base: {base}\n"))


def test_base_chains_and_cycles_are_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # a packaged config with a base of its own (a chain; base: itself is the cycle)
    from shimmy_env import resources

    chained = _write(tmp_path, "base: ppo\n", "ppo_chained.yaml")
    cyclic = _write(tmp_path, "base: ppo_cyclic\n", "ppo_cyclic.yaml")
    names = (*CONFIG_NAMES, "ppo_chained", "ppo_cyclic")
    real = resources.config_path
    monkeypatch.setattr(resources, "CONFIG_NAMES", names)
    monkeypatch.setattr(resources, "config_path",
                        lambda n: {"ppo_chained": chained, "ppo_cyclic": cyclic}.get(str(n)) or real(n))
    with pytest.raises(ConfigError, match="base 'ppo_chained' has a base of its own"):
        load(_write(tmp_path, "base: ppo_chained\n"))
    with pytest.raises(ConfigError, match="base 'ppo_cyclic' has a base of its own"):
        load(cyclic)


@pytest.mark.parametrize("text", [
    "NLGShimmy-v0:\n  n_timesteps: 1000\n  gamma: 0.9\n  gamma: 0.99\n",
    "NLGShimmy-v0:\n  n_timesteps: 1000\n  env_kwargs: {c_min: 1.0, c_min: 2.0}\n",
    "NLGShimmy-v0:\n  n_timesteps: 1000\nNLGShimmy-v0:\n  n_timesteps: 2000\n",
    "base: ppo\nbase: sac\n",
])
def test_duplicate_keys_are_errors(tmp_path: Path, text: str) -> None:
    with pytest.raises(ConfigError, match=r"invalid YAML at line \d+, column \d+: duplicate key .* \(first at line"):
        load(_write(tmp_path, text))


def test_packaged_configs_have_no_duplicate_keys() -> None:
    for name in CONFIG_NAMES:
        assert load(name).name == name, config_path(name)


def test_study_help_lists_every_packaged_config() -> None:
    out = subprocess.run([sys.executable, "-m", "shimmy_env", "study", "--help"], capture_output=True, text=True,
                         timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    text = " ".join(out.stdout.split())
    assert f"({', '.join(CONFIG_NAMES)})" in text
