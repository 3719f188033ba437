"""Tests of the env's configuration (EnvConfig) and array layout (named rows / channels)."""

from __future__ import annotations

import dataclasses
import inspect
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import shimmy_env
from shimmy_env.envs import (
    EnvConfig,
    NLGShimmyCore,
    NLGShimmyEnv,
    NLGShimmyVectorEnv,
    action_of_command,
    command_of_action,
)
from shimmy_env.envs import layout as L
from shimmy_env.envs import observation as observation_mod


# ---------------------------------------------------------------------------- layout
def test_info_and_reward_term_keys_come_from_the_layout() -> None:
    assert L.INFO_KEYS == tuple(k for k, _, _ in L.INFO_FIELDS)
    assert L.REWARD_TERM_KEYS == tuple(k for k, _ in L.REWARD_TERMS)
    assert L.OUT_ROWS == ("reward", "terminated", *L.INFO_KEYS, *(f"term:{k}" for k in L.REWARD_TERM_KEYS))
    env = gym.make("NLGShimmy-v0")
    env.reset(seed=0)
    _, r, _, _, info = env.step(np.zeros(1, np.float32))
    assert tuple(k for k in info if k != "reward_terms") == L.INFO_KEYS
    assert tuple(info["reward_terms"]) == L.REWARD_TERM_KEYS
    assert sum(info["reward_terms"].values()) == pytest.approx(r, abs=1e-12)
    venv = NLGShimmyVectorEnv(num_envs=3)
    venv.reset(seed=0)
    *_, vinfo = venv.step(np.zeros((3, 1), np.float32))
    assert {k for k in vinfo if not k.startswith("_")} == set(L.INFO_KEYS) | {"reward_terms"}
    assert tuple(vinfo["reward_terms"]) == L.REWARD_TERM_KEYS
    assert NLGShimmyCore(2).new_out().shape == (L.N_OUT, 2) == (len(L.OUT_ROWS), 2)


@pytest.mark.parametrize("mode", L.OBSERVATION_MODES)
def test_observation_channels_spaces_and_codec_come_from_the_layout(mode: str) -> None:
    env = NLGShimmyEnv(observation_mode=mode)
    sp: Any = env.observation_space
    assert sp.shape == (L.N_OBS[mode],) == (len(L.OBS_CHANNELS[mode]),)
    low, high = L.observation_bounds(mode, env.config.v_obs_max)
    np.testing.assert_array_equal(sp.low, np.array(low, np.float32))
    np.testing.assert_array_equal(sp.high, np.array(high, np.float32))
    obs, _ = env.reset(seed=1)
    assert tuple(env.codec.decode(obs, mode)) == L.OBS_NAMES[mode]
    assert observation_mod.STATE_OBS_NAMES is L.STATE_OBS_NAMES
    assert observation_mod.SENSOR_OBS_NAMES is L.SENSOR_OBS_NAMES


def test_mode_tables_follow_the_channel_tuple() -> None:
    """The extension point: appending a channel to a mode's tuple is all the kernels' tables need."""
    extra = (*L.OBS_CHANNELS["state"], L.ObsChannel("hub_accel", L.LOG, L.SRC_HUB, "hub_accel_g"))
    col, src, scale, nrow, nch, (v,), (c,) = L.mode_tables(extra)
    assert col == (0, 1, 2, 3, 4, 7) and src[-1] == L.SRC_HUB and scale[-1] == L.LOG_SCALES.index("hub_accel")
    assert nrow[-1] == L.C_N_HUB and nch[:-1] == (-1,) * 5 and (v, c) == (5, 6)
    assert L.mode_tables(L.OBS_CHANNELS["state"])[:3] == (L.STATE_LOG_COL, L.STATE_LOG_SRC, L.STATE_LOG_SCALE)
    with pytest.raises(ValueError, match="no scale"):
        L.mode_tables((*extra, L.ObsChannel("wear", L.LOG, 0)))
    with pytest.raises(ValueError, match="one speed"):
        L.mode_tables(extra[:5])


def test_layout_names_are_distinct_and_complete() -> None:
    assert len(set(L.CFG_NAMES)) == len(L.CFG_NAMES) and L.N_CFG == len(L.CFG_NAMES) + 2 * len(L.LOG_SCALES)
    assert sorted(L.CFG[n] for n in L.CFG_NAMES) == list(range(len(L.CFG_NAMES)))
    def named(prefix: str, skip: tuple[str, ...] = ()) -> list[int]:
        return sorted(v for k, v in vars(L).items() if k.startswith(prefix) and k not in skip and isinstance(v, int))

    assert named("E_") == list(range(L.N_E))  # every E row has exactly one name
    assert named("O_", ("O_INFO", "O_TERMS")) == list(range(L.N_OUT))  # and every output row
    assert all(L.OUT_INDEX[f"term:{k}"] >= L.O_TERMS for k in L.REWARD_TERM_KEYS)
    assert set(L.NOISE_SOURCES) == {f.name for f in dataclasses.fields(shimmy_env.envs.SensorNoise)}
    cfg = EnvConfig(reward={"effort": 0.3}, sensor_noise={"theta_rad": 2e-5}).config_vector(time_limit=9)
    assert cfg.shape == (L.N_CFG,)
    assert (cfg[L.C_W_EFF], cfg[L.C_N_TH], cfg[L.C_TLIM], cfg[L.C_CMAX]) == (0.3, 2e-5, 9.0, 200.0)


# ---------------------------------------------------------------------------- EnvConfig
def test_env_config_normalises_and_round_trips() -> None:
    cfg = EnvConfig(params="literal_damping", c_max=250, reward={"effort": 0.5}, speed_range_kmh=[20, 30])  # type: ignore[arg-type]
    assert cfg.c_max == 250.0 and isinstance(cfg.c_max, float) and cfg.speed_range_kmh == (20.0, 30.0)
    assert cfg.reward.effort == 0.5 and cfg.params.damping == "literal"
    assert dataclasses.replace(cfg) == cfg and EnvConfig.from_kwargs(cfg) is cfg
    assert EnvConfig.from_kwargs(cfg, c_min=10.0) == dataclasses.replace(cfg, c_min=10.0)
    assert cfg.n_sub == 32 and cfg.substep_s == pytest.approx(2e-3 / 32) and cfg.y_limit == pytest.approx(0.0375)
    with pytest.raises(TypeError):
        EnvConfig(no_such_argument=1)  # type: ignore[call-arg]


def test_env_config_messages_name_the_value_and_its_range() -> None:
    with pytest.raises(ValueError, match=r"c_max = -5.0 N m s/rad is out of range: must be in \(0, 1e\+07\]"):
        EnvConfig(c_max=-5.0)
    with pytest.raises(ValueError, match=r"theta_limit_rad = 2.0 rad is out of range: must be in \[0.0001, 1\]"):
        EnvConfig(theta_limit_rad=2.0)
    with pytest.raises(ValueError, match=r"profile_steps = 0 must be an integer in \[1, 1e7\]"):
        EnvConfig(profile_steps=0)


def test_envs_take_a_config_and_keyword_overrides() -> None:
    base = EnvConfig(c_max=300.0, observation_mode="sensor")
    env = gym.make("NLGShimmy-v0", config=base, c_min=10.0)
    u: Any = env.unwrapped
    assert (u.c_min, u.c_max, u.observation_mode) == (10.0, 300.0, "sensor") and u.config.c_min == 10.0
    venv = gym.make_vec("NLGShimmy-v0", num_envs=2, vectorization_mode="vector_entry_point", config=base)
    vu: Any = venv.unwrapped
    assert vu.c_max == 300.0 and vu.single_observation_space.shape == (5,)
    # the keyword names the configuration checkers read (evaluation, agents.config)
    sig = inspect.signature(NLGShimmyCore.__init__).parameters
    for f in dataclasses.fields(EnvConfig):
        assert sig[f.name].default == f.default
    assert {"self", "num_envs", "config"} <= set(sig)


def test_action_mapping_is_defined_once_and_inverts() -> None:
    c = np.array([0.0, 37.5, 200.0])
    np.testing.assert_allclose(command_of_action(action_of_command(c, 0.0, 200.0), 0.0, 200.0), c, atol=1e-12)
    env = NLGShimmyEnv(c_min=20.0, c_max=120.0)
    env.reset(seed=0)
    a = env.action_for(70.0)
    assert a[0] == np.float32(action_of_command(70.0, 20.0, 120.0)) == np.float32(0.0)
    _, _, _, _, info = env.step(a)
    assert info["C_Sh_command"] == pytest.approx(command_of_action(float(a[0]), 20.0, 120.0))


def test_core_accessors_are_read_only() -> None:
    core = NLGShimmyCore(3)
    core.reset_rows(np.arange(3))
    for view in (core.states(), core.reset_observations(), core.accelerations(), core.speeds(), core.free_plays(),
                 core.steps):
        with pytest.raises(ValueError):
            view[0] = 1.0
    x = core.states().copy()
    core.step(np.zeros(3, np.float32))
    assert not np.array_equal(core.states(), x)  # live views
    assert core.steps.tolist() == [1.0, 1.0, 1.0]


# ---------------------------------------------------------------------------- the recipe, end to end
_ADD_CHANNEL = """        ObsChannel("Delta", LOG, X_DELTA),
        ObsChannel("V", SPEED),
        ObsChannel("C_Sh", DAMPER),
        ObsChannel("hub_accel", LOG, SRC_HUB),
    ),"""

_PROBE = textwrap.dedent("""
    import json, sys
    import gymnasium as gym
    import numpy as np
    import shimmy_env
    from shimmy_env.control import CONTROLLER_KINDS, make_controller
    from shimmy_env.envs import NLGShimmyEnv
    from shimmy_env.resources import POLICY_NAMES
    env = NLGShimmyEnv()
    obs, _ = env.reset(seed=3)
    for _ in range(5):
        obs, *_ = env.step(np.array([0.2], np.float32))
    acc = env.core.accelerations()[0]
    hub = acc[0] + env.params.L * acc[1]
    ref = float(env.codec.encode_log(np.array([hub]), ("hub_accel",))[0])

    def episode(env, ctrl, n=40):
        # closed loop: the controller drives the env; its actions and the observations, as lists
        obs, _ = env.reset(seed=5)
        if hasattr(ctrl, "attach_env"):  # a planner on the env's own state (mpc_oracle), as the evaluation does
            ctrl.attach_env(env.core, [0])
        state, start, acts, seen = None, np.ones(1, bool), [], [obs.tolist()]
        for _ in range(n):
            a, state = ctrl.predict(obs[None], state, start, True)
            obs, *_ = env.step(np.asarray(a, np.float32).reshape(1))
            start = np.zeros(1, bool)
            acts.append(float(np.asarray(a).reshape(-1)[0]))
            seen.append(obs.tolist())
        return {"actions": acts, "obs": seen}

    # every registered law (its default parameters, and the speed-scheduled forms), in both modes
    specs = {k: k for k in CONTROLLER_KINDS}
    specs.update({"passive": "passive:100", "onoff:V": "onoff:speed_exponent=1",
                  "ramp:V": "ramp:speed_exponent=1"})
    laws = {}
    for mode in ("state", "sensor"):
        for key, spec in specs.items():
            e = NLGShimmyEnv(observation_mode=mode)
            try:
                ctrl = make_controller(spec, e)
            except ValueError as err:
                laws[f"{mode}/{key}"] = {"refused": str(err)}
                continue
            laws[f"{mode}/{key}"] = episode(e, ctrl)
    # the shipped policies, in their own training envs (refused if their observation changed)
    for name in POLICY_NAMES:
        try:
            ctrl = make_controller(name)
        except ValueError as err:
            laws[name] = {"refused": str(err)}
            continue
        card = ctrl.model_card
        laws[name] = episode(gym.make(card.env_id, **dict(card.env_kwargs)), ctrl)
    print(json.dumps({"n_obs": int(obs.shape[0]), "space": list(env.observation_space.shape),
                      "last": float(obs[-1]), "ref": ref, "names": list(env.codec.decode(obs)),
                      "kinds": sorted(CONTROLLER_KINDS), "policies": list(POLICY_NAMES), "laws": laws}))
""")


@pytest.mark.slow
def test_recipe_add_an_observation_channel_in_the_layout_only(tmp_path: Path) -> None:
    """The layout recipe: a state-mode hub-acceleration channel is one line in layout.py; the
    kernels (whose numba cache is stale after the edit, and is detected so) follow, and so does
    every controller: each registered law (and each shipped policy) drives the env in closed
    loop before and after the edit, and reads the same values by channel name (its actions and
    the old channels are bit-identical); a policy trained on the old observation is refused with
    a message naming the changed shape."""
    import json

    from shimmy_env.control import CONTROLLER_KINDS
    from shimmy_env.resources import POLICY_NAMES

    pkg = tmp_path / "src"
    shutil.copytree(Path(shimmy_env.__file__).parent, pkg / "shimmy_env",
                    ignore=shutil.ignore_patterns("__pycache__"))
    env = {**os.environ, "PYTHONPATH": str(pkg), "NUMBA_CACHE_DIR": str(tmp_path / "numba_cache")}

    def probe() -> dict:
        out = subprocess.run([sys.executable, "-c", _PROBE], env=env, cwd=tmp_path, capture_output=True, text=True,
                             timeout=900)
        assert out.returncode == 0, out.stderr[-3000:]
        return json.loads(out.stdout.strip().splitlines()[-1])

    before = probe()  # compiles (and caches) the kernels for the shipped layout
    assert before["n_obs"] == 7 and before["names"][-1] == "C_Sh"
    lay = pkg / "shimmy_env" / "envs" / "layout.py"
    src = lay.read_text()
    old = _ADD_CHANNEL.replace('        ObsChannel("hub_accel", LOG, SRC_HUB),\n', "")
    assert src.count(old) == 1
    lay.write_text(src.replace(old, _ADD_CHANNEL))
    after = probe()  # same numba cache directory: kernels.py is unchanged, the layout is not
    assert after["n_obs"] == 8 and after["space"] == [8] and after["names"][-1] == "hub_accel"
    assert after["last"] == pytest.approx(after["ref"], abs=1.2e-7)

    # every registered controller ran, in each mode it supports, before and after
    assert before["kinds"] == after["kinds"] == sorted(CONTROLLER_KINDS)
    assert before["policies"] == after["policies"] == list(POLICY_NAMES)
    laws_b, laws_a = before["laws"], after["laws"]
    assert set(laws_b) == set(laws_a)
    for kind in CONTROLLER_KINDS:
        ran = [k for k in laws_b if k.split("/")[-1].split(":")[0] == kind and "actions" in laws_b[k]]
        assert ran, f"controller {kind!r} ran in no observation mode"
    assert "actions" in laws_b["state/clipped"] and "actions" in laws_b["state/scheduled"]
    assert "refused" in laws_b["state/clipped_kf"]  # a sensor-mode law: refused in state mode
    assert "actions" in laws_a["state/clipped_kf"]  # until the state mode observes the hub acceleration
    for key, b in laws_b.items():
        a = laws_a[key]
        if key == "ppo_default":  # trained on the 7-channel state observation: refused, saying why
            assert "actions" in b and set(a) == {"refused"}
            assert "observation_space differs" in a["refused"] and "shape (7,) vs (8,)" in a["refused"]
            continue
        if "refused" in b:  # refused before: still refused, unless it lacked just the new channel
            assert a == b or ("actions" in a and "needs ['hub_accel']" in b["refused"]), key
            continue
        assert "actions" in a, (key, a)
        assert a["actions"] == b["actions"], key  # the law read the same values: bit-identical actions
        old_cols = [row[:len(b["obs"][0])] for row in a["obs"]]
        assert old_cols == b["obs"], key
        if key.startswith("state/"):
            assert all(len(row) == 8 for row in a["obs"]), key


def test_unknown_env_keyword_names_the_nearest_fields() -> None:
    import gymnasium as gym

    import shimmy_env  # noqa: F401  (registers the ids)

    with pytest.raises(TypeError, match=r"'actuator_tau' \(did you mean 'actuator_tau_s'\?\)"):
        EnvConfig.from_kwargs(None, actuator_tau=0.015)
    with pytest.raises(TypeError, match=r"'zzz'; the keywords are EnvConfig's fields: .*c_min"):
        EnvConfig.from_kwargs(EnvConfig(), zzz=1)
    # the env ids say the same through gym.make
    with pytest.raises(TypeError, match="did you mean 'c_min'"):
        gym.make("NLGShimmyRealistic-v0", cmin=10.0)
