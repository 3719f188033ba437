"""The recipes of ARCHITECTURE.md ("Recipes"), each done end to end through its extension point.

* reward term and physics parameter: the package is copied to ``tmp_path``, the recipe's
  edits are applied there as exact text replacements (each must match once, so a test
  fails loudly when the code it edits moves), and the copy runs in a subprocess (its own
  package first on ``sys.path``, a private ``NUMBA_CACHE_DIR``).  The unmodified package
  (this process) is the reference for "nothing else changed", bit for bit.  Slow: the
  copy recompiles the numba kernels.
* controller: no copy; a law registered in ``control.registry.CONTROLLER_KINDS`` runs
  through ``make_controller`` and ``evaluate``.

(The observation-channel recipe is ``tests/envs/test_env_layout.py::
test_recipe_add_an_observation_channel_in_the_layout_only``.)
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import textwrap
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.optimize import brentq

import shimmy_env
from shimmy_env.control import CONTROLLER_KINDS, Controller, ControllerConfig, make_controller
from shimmy_env.control.registry import valid_specs
from shimmy_env.evaluation import EvalGrid, evaluate
from shimmy_env.physics import (
    COEF_NAMES,
    KMH,
    NLGParams,
    critical_speed,
    pack_coefficients,
    paper_initial_state,
    run_windows,
    simulate,
)


# ---------------------------------------------------------------------------- helpers
def _copy_package(tmp_path: Path) -> tuple[Path, dict[str, str]]:
    """A copy of the installed-or-worktree ``shimmy_env`` under tmp_path/src and the
    environment that runs it (copy first on sys.path, private numba cache)."""
    src = tmp_path / "src"
    shutil.copytree(Path(shimmy_env.__file__).parent, src / "shimmy_env",
                    ignore=shutil.ignore_patterns("__pycache__"))
    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_CACHE_DIR": str(tmp_path / "numba_cache"),
           "RECIPE_PACKAGE": str(src / "shimmy_env")}
    return src / "shimmy_env", env


def _edit(path: Path, edits: tuple[tuple[str, str], ...]) -> None:
    """Apply exact text replacements to ``path``; each ``old`` must occur exactly once."""
    text = path.read_text()
    for old, new in edits:
        assert text.count(old) == 1, f"{path.name}: the recipe's anchor {old!r} no longer occurs once"
        text = text.replace(old, new)
    path.write_text(text)


def _run(script: str, env: dict[str, str], cwd: Path, *args: str) -> Any:
    """Run ``script`` in a fresh interpreter (checking that it imports the copy); its last
    stdout line is JSON."""
    check = ("import os as _os, shimmy_env as _pkg\n"
             "assert _os.path.dirname(_pkg.__file__) == _os.environ['RECIPE_PACKAGE'], _pkg.__file__\n")
    out = subprocess.run([sys.executable, "-c", check + script, *args], env=env, cwd=cwd, capture_output=True,
                         text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-4000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------------- recipe: a reward term
# The term: a penalty on the damper's rate of change, -w * |C_Sh - C_Sh_prev| / c_max per step,
# with its weight RewardWeights.damper_rate (default 0: the default env is unchanged).  It needs
# the applied C_Sh from before the step, so it also adds a per-env row E_CPREV (written by the
# pre-step, which already reads the old value for the actuator lag).
_REWARD_LAYOUT = (
    ('    "w_effort",\n', '    "w_effort",\n    "w_damper_rate",\n'),
    ('C_W_OSC, C_W_ACC, C_W_EFF = (CFG[n] for n in ("w_oscillation", "w_acceleration", "w_effort"))\n',
     'C_W_OSC, C_W_ACC, C_W_EFF = (CFG[n] for n in ("w_oscillation", "w_acceleration", "w_effort"))\n'
     'C_W_DRATE = CFG["w_damper_rate"]\n'),
    ('(mr_saturation > 0)\n)',
     '(mr_saturation > 0)\n'
     '    "C_Sh_prev",  # applied damper coefficient before the current step [N m s/rad]\n)'),
    ("E_CCMD, E_CAPP, E_THREF, E_V, E_PROF, E_L, E_KEY, E_STEP, E_TRK, E_CUR = (",
     "E_CCMD, E_CAPP, E_THREF, E_V, E_PROF, E_L, E_KEY, E_STEP, E_TRK, E_CUR, E_CPREV = ("),
    ('    ("accel_excess", "-w_exc * clip(max|hub accel| / accel_limit - 1, 0, accel_excess_cap)"),\n',
     '    ("accel_excess", "-w_exc * clip(max|hub accel| / accel_limit - 1, 0, accel_excess_cap)"),\n'
     '    ("damper_rate", "-w_rate * |C_Sh - C_Sh_prev| / c_max"),\n'),
    ("O_T_OSC, O_T_ACC, O_T_EFF, O_T_FAIL, O_T_EXC = (", "O_T_OSC, O_T_ACC, O_T_EFF, O_T_FAIL, O_T_EXC, O_T_DRATE = ("),
)
_REWARD_CONFIG = (
    ("    effort: float = 0.2\n", "    effort: float = 0.2\n    damper_rate: float = 0.0\n"),
    ("    deadband : float\n",
     "    damper_rate : float\n        Weight of the damper-rate term |C_Sh - C_Sh_prev| / c_max [-], in [0, 1e6].\n"
     "    deadband : float\n"),
    ('for name in ("oscillation", "acceleration", "effort", "deadband", "accel_excess"):',
     'for name in ("oscillation", "acceleration", "effort", "damper_rate", "deadband", "accel_excess"):'),
    ("return float(self.oscillation + self.acceleration + self.effort + self.accel_excess * self.accel_excess_cap)",
     "return float(self.oscillation + self.acceleration + self.effort + self.accel_excess * self.accel_excess_cap"
     " + self.damper_rate)"),
    ("        cfg[lo.C_W_EFF] = rw.effort\n",
     "        cfg[lo.C_W_EFF] = rw.effort\n        cfg[lo.C_W_DRATE] = rw.damper_rate\n"),
)
_REWARD_KERNELS = (
    ("    C_W_ACC,\n", "    C_W_ACC,\n    C_W_DRATE,\n"),
    ("    E_CCMD,\n", "    E_CCMD,\n    E_CPREV,\n"),
    ("    O_T_ACC,\n", "    O_T_ACC,\n    O_T_DRATE,\n"),
    ("            c_old = E[E_CAPP, b]\n", "            c_old = E[E_CAPP, b]\n            E[E_CPREV, b] = c_old\n"),
    ("            i_cmd = _command_of_action(a, c_min, c_max)  # the current, in coefficient units\n",
     "            i_cmd = _command_of_action(a, c_min, c_max)  # the current, in coefficient units\n"
     "            E[E_CPREV, b] = E[E_CAPP, b]\n"),
    ('"inv_T", "inv_cost_glim"))',
     '"inv_T", "inv_cost_glim", "w_drate"))'),
    ("    w_eff = cfg[C_W_EFF]\n", "    w_eff = cfg[C_W_EFF]\n    w_drate = cfg[C_W_DRATE]\n"),
    ("w_osc + w_acc + w_eff + w_exc * exc_cap, dead,", "w_osc + w_acc + w_eff + w_exc * exc_cap + w_drate, dead,"),
    ("1.0 / (G0 * cfg[C_COST_ALIM]))\n", "1.0 / (G0 * cfg[C_COST_ALIM]), w_drate)\n"),
    ("    t_eff = -pc.w_eff * eff\n",
     "    t_eff = -pc.w_eff * eff\n    t_drate = -pc.w_drate * abs(c - E[E_CPREV, b]) * pc.inv_cmax\n"),
    ("    out[O_REW, b] = (((t_osc + t_acc) + t_eff) - pen) + t_exc",
     "    out[O_REW, b] = ((((t_osc + t_acc) + t_eff) - pen) + t_exc) + t_drate"),
    ("    out[O_T_FAIL, b] = -pen\n", "    out[O_T_FAIL, b] = -pen\n    out[O_T_DRATE, b] = t_drate\n"),
)

#: Runs the single env on a fixed seed and action sequence (exec'd here against the package
#: under test, and in the subprocess against the edited copy).
_ENV_RUN = textwrap.dedent("""
    import numpy as np
    from shimmy_env.envs import NLGShimmyEnv

    def run_env(reward=None, n=40):
        env = NLGShimmyEnv(reward=reward)
        env.reset(seed=7)
        out = {"c0": float(env.core.c_applied()[0]), "c_max": float(env.c_max), "steps": []}
        for k in range(n):
            a = np.array([np.sin(0.7 * k)], np.float32)  # commands sweeping the damper range
            _, r, term, trunc, info = env.step(a)
            out["steps"].append({"reward": float(r), "C_Sh": float(info["C_Sh"]), "ended": bool(term or trunc),
                                 "terms": {key: float(v) for key, v in info["reward_terms"].items()}})
        return out
""")

_REWARD_PROBE = _ENV_RUN + textwrap.dedent("""
    import json
    from shimmy_env.envs import EnvConfig, NLGShimmyVectorEnv, RewardWeights
    from shimmy_env.envs import layout as L

    res = {"default": run_env(), "weighted": run_env({"damper_rate": 0.5}), "keys": list(L.REWARD_TERM_KEYS)}
    venv = NLGShimmyVectorEnv(num_envs=2, reward={"damper_rate": 0.5})
    venv.reset(seed=0)
    *_, vinfo = venv.step(np.array([[1.0], [-1.0]], np.float32))
    res["vector_keys"] = list(vinfo["reward_terms"])
    rw = RewardWeights(damper_rate=0.5)
    res["weight"] = rw.damper_rate
    res["total"] = rw.total
    res["cfg_row"] = float(EnvConfig(reward=rw).config_vector()[L.C_W_DRATE])
    try:
        RewardWeights(damper_rate=-1.0)
        res["error"] = None
    except ValueError as e:
        res["error"] = str(e)
    print(json.dumps(res))
""")


@pytest.mark.slow
def test_recipe_add_a_reward_term(tmp_path: Path) -> None:
    """Reward-term recipe: layout.py, config.py, kernels.py, nothing else; the term shows up
    in info["reward_terms"] (single and vector env), the reward is the sum of the terms and
    the other terms are bit-identical to the unmodified env's."""
    pkg, env = _copy_package(tmp_path)
    _edit(pkg / "envs" / "layout.py", _REWARD_LAYOUT)
    _edit(pkg / "envs" / "config.py", _REWARD_CONFIG)
    _edit(pkg / "envs" / "kernels.py", _REWARD_KERNELS)
    got = _run(_REWARD_PROBE, env, tmp_path)

    ns: dict[str, Any] = {}
    exec(_ENV_RUN, ns)  # the same run against the unmodified package (this process)
    ref = ns["run_env"]()
    old_keys = list(ref["steps"][0]["terms"])
    assert got["keys"] == [*old_keys, "damper_rate"] and got["vector_keys"] == got["keys"]
    assert not any(s["ended"] for s in ref["steps"])  # (no failure: the failure term is 0 throughout)

    # default weight 0: the default env is unchanged, bit for bit, and the new term is zero
    for s, r in zip(got["default"]["steps"], ref["steps"]):
        assert s["reward"] == r["reward"] and s["C_Sh"] == r["C_Sh"]
        assert {k: s["terms"][k] for k in old_keys} == r["terms"] and s["terms"]["damper_rate"] == 0.0

    # weight 0.5: the new term is -w |C_Sh - C_Sh_prev| / c_max, the others are untouched
    w, run = 0.5, got["weighted"]
    c_prev, c_max = run["c0"], run["c_max"]
    assert c_prev == ref["c0"]
    n_moving = 0
    for s, r in zip(run["steps"], ref["steps"]):
        assert s["C_Sh"] == r["C_Sh"]
        assert {k: s["terms"][k] for k in old_keys} == r["terms"]
        expected = -w * abs(s["C_Sh"] - c_prev) * (1.0 / c_max)
        assert s["terms"]["damper_rate"] == expected
        assert s["reward"] == r["reward"] + expected
        assert s["reward"] == pytest.approx(sum(s["terms"].values()), abs=1e-12)
        n_moving += expected < 0.0
        c_prev = s["C_Sh"]
    assert n_moving >= len(run["steps"]) - 1  # the sinusoidal commands move the damper every step

    # RewardWeights takes the weight (into the config vector and the reward's bound) and validates it
    assert got["weight"] == 0.5 and got["cfg_row"] == 0.5 and got["total"] == pytest.approx(1.8)
    assert got["error"] is not None and "RewardWeights.damper_rate = -1.0" in got["error"]
    assert "out of range" in got["error"]


# ---------------------------------------------------------------------------- recipe: a physics parameter
# The parameter: K_y [N/m], an extra lateral spring in parallel with the strut (a side
# brace), default 0.  Eq. (1) becomes m y'' + m L_cg theta'' + C_S y' + (K_S + K_y) y + F_N = 0.
# It enters the packed coefficients through the existing K_S column, so the step maps
# (newmark.py) and the coefficient layout (layout.py) are untouched.
_PARAM_PARAMS = (
    ('    theta_fp: float = field(default=0.0, metadata=_unit("rad", "θ_fp", "torsional free play"))\n',
     '    theta_fp: float = field(default=0.0, metadata=_unit("rad", "θ_fp", "torsional free play"))\n'
     '    K_y: float = field(default=0.0, metadata=_unit("N/m", "K_y", "extra lateral spring (parallel to K_S)"))\n'),
    ('    damping : {"ratio", "literal"}\n',
     "    K_y : float\n        Extra lateral spring in parallel with the strut [N/m]. >= 0 (0: the paper's model).\n"
     '    damping : {"ratio", "literal"}\n'),
    ('        "theta_fp": (0.0, False),\n', '        "theta_fp": (0.0, False),\n        "K_y": (0.0, False),\n'),
    ('        "theta_fp": (0.0, 1.0),\n', '        "theta_fp": (0.0, 1.0),\n        "K_y": (0.0, 1e10),\n'),
)
_PARAM_MODEL = (
    ("C_S y' + K_S y + F_N = 0                          (1)", "C_S y' + (K_S + K_y) y + F_N = 0                  (1)"),
    ("``K_S``        K_S             N/m           strut lateral stiffness\n",
     "``K_S``        K_S             N/m           strut lateral stiffness\n"
     "``K_y``        K_y             N/m           extra lateral spring, parallel to K_S\n"),
    ('        out[i] = [0.0 if (steering_free and n == "K_theta") else getattr(p, n) for n in COEF_NAMES]\n',
     '        out[i] = [0.0 if (steering_free and n == "K_theta") else getattr(p, n) for n in COEF_NAMES]\n'
     '        out[i, COEF_INDEX["K_S"]] += p.K_y  # in parallel with the strut: the step maps read K_S + K_y\n'),
    ("    K = np.diag([params.K_S, K_theta])", "    K = np.diag([params.K_S + params.K_y, K_theta])"),
)

_K_Y = 0.5 * NLGParams().K_S  # [N/m]
_V_SIM = 150.0 * KMH  # [m/s]


def _windows_args(p: NLGParams) -> dict[str, Any]:
    """Inputs of a 4-window run_windows call from the paper's IC (200 substeps per window)."""
    return {"x": paper_initial_state(p)[None].copy(), "V": np.full((1, 4), _V_SIM), "c_sh": np.full((1, 4), 50.0),
            "h": p.dt_from_dtau(0.01), "n_sub": 200}


_PARAM_PROBE = textwrap.dedent("""
    import json, sys
    import numpy as np
    from shimmy_env.physics import (KMH, NLGParams, critical_speed, eigen_analysis, pack_coefficients,
                                    paper_initial_state, run_windows, simulate, state_matrix)

    k_y, V, out = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
    p0 = NLGParams(theta_fp=5e-4)
    pk = p0.replace(K_y=k_y)
    from shimmy_env.envs import EnvConfig
    res = {"default": NLGParams().K_y, "table": NLGParams.markdown_table(),
           "env_K_y": EnvConfig(params={"K_y": k_y}).params.K_y,
           "vc0": critical_speed(p0).speed_kmh, "vck": critical_speed(pk).speed_kmh,
           "vck_free": critical_speed(pk, steering_free=True).speed_kmh}
    try:
        NLGParams(K_y=-1.0)
        res["error"] = None
    except ValueError as e:
        res["error"] = str(e)
    arrays = {"coef0": pack_coefficients(p0), "coefk": pack_coefficients(pk),
              "A0": state_matrix(p0, V), "Ak": state_matrix(pk, V), "eigk": eigen_analysis(pk, V).eigenvalues}
    for name, p in (("0", p0), ("k", pk)):
        r = simulate(p, V, 0.2)
        arrays["sim" + name] = np.stack([r.t, r.y, r.theta, r.y_dot, r.theta_dot, r.Delta, r.hub_accel])
    x = paper_initial_state(pk)[None].copy()
    run_windows(x, pack_coefficients(pk), np.full((1, 4), V), np.full((1, 4), 50.0), pk.dt_from_dtau(0.01), 200)
    arrays["windows_k"] = x
    np.savez(out, **arrays)
    print(json.dumps(res))
""")


def _state_matrix_with_k_y(p: NLGParams, V: float, k_y: float, *, steering_free: bool = False) -> NDArray[Any]:
    """The state matrix of eqs. (1)-(5) with K_S -> K_S + k_y, written out here with numpy."""
    L, c = p.L, p.C_Sh
    M = np.array([[p.m, p.m * p.L_cg], [p.m * p.L_cg, p.I]])
    b = np.array([1.0, L])
    C = np.diag([p.C_S, p.C_theta + c]) + p.C_Delta * np.outer(b, b)
    K = np.diag([p.K_S + k_y, 0.0 if steering_free else p.K_theta]) + p.C_Delta * V * np.outer(b, [0.0, 1.0])
    Mi = np.linalg.inv(M)
    A = np.zeros((5, 5))
    A[0, 2] = A[1, 3] = 1.0
    A[2:4, 0:2] = -Mi @ K
    A[2:4, 2:4] = -Mi @ C
    A[2:4, 4] = -Mi @ (p.K_Delta * b)
    A[4, 1], A[4, 2], A[4, 3] = V, 1.0, L  # Delta' = V theta + y' + L theta'
    return A


def _critical_kmh(p: NLGParams, k_y: float, *, steering_free: bool = False) -> float:
    """Lowest speed [km/h] with a growing eigenvalue of :func:`_state_matrix_with_k_y`."""
    def g(v_kmh: float) -> float:
        A = _state_matrix_with_k_y(p, v_kmh * KMH, k_y, steering_free=steering_free)
        return float(np.linalg.eigvals(A).real.max())

    vs = np.arange(1.0, 1000.0, 1.0)
    i = int(np.argmax([g(v) >= 0.0 for v in vs]))
    assert i > 0
    return float(brentq(g, vs[i - 1], vs[i], xtol=1e-6))


@pytest.mark.slow
def test_recipe_add_a_physics_parameter(tmp_path: Path) -> None:
    """Physics-parameter recipe: params.py and model.py only (the parameter folds into a packed
    coefficient, so layout.py and newmark.py stay as they are); the default reproduces the old
    results bit for bit, the new value moves the dynamics as the equations say."""
    pkg, env = _copy_package(tmp_path)
    _edit(pkg / "physics" / "params.py", _PARAM_PARAMS)
    _edit(pkg / "physics" / "model.py", _PARAM_MODEL)
    npz = tmp_path / "probe.npz"
    got = _run(_PARAM_PROBE, env, tmp_path, repr(_K_Y), repr(_V_SIM), str(npz))
    a = np.load(npz)
    p0 = NLGParams(theta_fp=5e-4)

    # the field: default 0, in the README table generator, validated with a message naming it
    assert got["default"] == 0.0
    assert "| `K_y` | K_y | N/m | 0 |" in got["table"]
    assert got["error"] is not None and "NLGParams.K_y = -1.0 N/m is out of range" in got["error"]
    assert got["env_K_y"] == _K_Y  # the env's params= mapping takes the new field as it is

    # default value: bit-identical to the unmodified package (this process)
    np.testing.assert_array_equal(a["coef0"], pack_coefficients(p0))
    ref = simulate(p0, _V_SIM, 0.2)
    np.testing.assert_array_equal(a["sim0"], np.stack([ref.t, ref.y, ref.theta, ref.y_dot, ref.theta_dot, ref.Delta,
                                                       ref.hub_accel]))
    assert got["vc0"] == critical_speed(p0).speed_kmh

    # K_y > 0: it enters the packed K_S column only, and the unchanged step maps integrate it
    # exactly as they integrate the unmodified package's coefficients with that column raised
    i_ks = COEF_NAMES.index("K_S")
    coef = pack_coefficients(p0)
    coef[0, i_ks] += _K_Y
    np.testing.assert_array_equal(a["coefk"], coef)
    w = _windows_args(p0)
    run_windows(w["x"], coef, w["V"], w["c_sh"], w["h"], w["n_sub"])
    np.testing.assert_array_equal(a["windows_k"], w["x"])
    assert not np.array_equal(a["simk"][1:], a["sim0"][1:])  # and it changes the time history

    # the linear model: the state matrix with K_S + K_y, its eigenvalues and critical speeds
    np.testing.assert_array_equal(a["A0"], _state_matrix_with_k_y(p0, _V_SIM, 0.0))
    np.testing.assert_allclose(a["Ak"], _state_matrix_with_k_y(p0, _V_SIM, _K_Y), rtol=1e-14, atol=0.0)
    lam = np.linalg.eigvals(_state_matrix_with_k_y(p0, _V_SIM, _K_Y))
    np.testing.assert_allclose(np.sort_complex(a["eigk"]), np.sort_complex(lam), rtol=1e-10)
    vc_k = _critical_kmh(p0, _K_Y)
    assert got["vck"] == pytest.approx(vc_k, abs=2e-3)
    assert got["vck_free"] == pytest.approx(_critical_kmh(p0, _K_Y, steering_free=True), abs=2e-3)
    # expected direction (from the matrices above): a side brace of half the strut's stiffness
    # lowers the steering-locked critical speed, here from 266.6 to about 244.5 km/h
    assert got["vc0"] - got["vck"] > 15.0 and got["vc0"] == pytest.approx(_critical_kmh(p0, 0.0), abs=2e-3)


# A parameter that does NOT fold into an existing coefficient needs the step maps too (four
# files): K_c [N m/rad], a torsional centring spring acting on theta everywhere (inside the
# free play as well, unlike K_theta), default 0.  Eq. (2) gains + K_c theta.  It is a new
# packed coefficient (layout.py), and newmark.py unpacks the coefficients and writes the
# end-of-step equilibrium by hand: K_c theta1 = K_c (thh + h^2/4 theta''1) adds K_c h^2/4 to
# S22 and -K_c (theta, h theta', h^2/4 theta'') to the theta row of R.
_COEF_PARAMS = (
    ('    theta_fp: float = field(default=0.0, metadata=_unit("rad", "θ_fp", "torsional free play"))\n',
     '    theta_fp: float = field(default=0.0, metadata=_unit("rad", "θ_fp", "torsional free play"))\n'
     '    K_c: float = field(default=0.0, metadata=_unit("N m/rad", "K_c", "torsional centring spring"))\n'),
    ('    damping : {"ratio", "literal"}\n',
     "    K_c : float\n        Torsional centring spring, acting inside the free play too [N m/rad]. >= 0.\n"
     '    damping : {"ratio", "literal"}\n'),
    ('        "theta_fp": (0.0, False),\n', '        "theta_fp": (0.0, False),\n        "K_c": (0.0, False),\n'),
    ('        "theta_fp": (0.0, 1.0),\n', '        "theta_fp": (0.0, 1.0),\n        "K_c": (0.0, 1e8),\n'),
)
_COEF_LAYOUT = (
    ('"K_Delta", "C_Delta", "theta_fp",\n)', '"K_Delta", "C_Delta", "theta_fp", "K_c",\n)'),
)
_COEF_MODEL = (
    ("(C_theta + C_Sh) theta' + M_theta(theta) + F_N L = 0  (2)",
     "(C_theta + C_Sh) theta' + K_c theta + M_theta(theta) + F_N L = 0  (2)"),
    ("    K = np.diag([params.K_S, K_theta])", "    K = np.diag([params.K_S, K_theta + params.K_c])"),
)
_COEF_NEWMARK = (
    ('"K_Delta", "C_Delta", "theta_fp")\nassert', '"K_Delta", "C_Delta", "theta_fp", "K_c")\nassert'),
    ("            a[o + 7 * s], a[o + 8 * s], a[o + 9 * s], a[o + 10 * s])",
     "            a[o + 7 * s], a[o + 8 * s], a[o + 9 * s], a[o + 10 * s], a[o + 11 * s])"),
    ("    m, I, L, L_cg, K_S, C_S, K_th, C_th, K_D, C_D, fp = c  # noqa: E741\n    mLcg = m * L_cg\n    Mth",
     "    m, I, L, L_cg, K_S, C_S, K_th, C_th, K_D, C_D, fp, K_c = c  # noqa: E741\n    mLcg = m * L_cg\n    Mth"),
    ("    r2 = -((C_th + csh) * vt + Mth + L * FN)\n", "    r2 = -(((C_th + csh) * vt + Mth + L * FN) + K_c * th)\n"),
    ("    m, I, L, L_cg, K_S, C_S, K_th, C_th, K_D, C_D, fp = c  # noqa: E741\n    mLcg = m * L_cg\n    C_t",
     "    m, I, L, L_cg, K_S, C_S, K_th, C_th, K_D, C_D, fp, K_c = c  # noqa: E741\n    mLcg = m * L_cg\n    C_t"),
    ("    S22 = I + C_t * gg + L * fa_t\n", "    S22 = I + C_t * gg + L * fa_t + K_c * bb\n"),
    ("_put_column(wk, mo, 1, -FN1, -L * FN1,", "_put_column(wk, mo, 1, -FN1, -L * FN1 - K_c,"),
    # (inside the negations: the compiler's multiply-add contraction of the column, and so the
    # default results, stay bit for bit; "-(...) - K_c h" would change them in the last bits)
    ("_put_column(wk, mo, 3, -FN3, -(C_t + L * FN3),", "_put_column(wk, mo, 3, -FN3, -(C_t + L * FN3 + K_c * h),"),
    ("_put_column(wk, mo, 6, -FN6, -(C_t * gg + L * FN6),",
     "_put_column(wk, mo, 6, -FN6, -(C_t * gg + L * FN6 + K_c * bb),"),
)
_K_C = 0.2 * NLGParams().K_theta  # [N m/rad]

_COEF_PROBE = textwrap.dedent("""
    import json, sys
    import numpy as np
    from shimmy_env.physics import (NLGParams, critical_speed, derivative, equilibrium_accel, pack_coefficients,
                                    simulate, state_matrix)

    k_c, V, out = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
    p0 = NLGParams(theta_fp=5e-4)
    pk = p0.replace(K_c=k_c)
    res = {"table": NLGParams.markdown_table(), "vck": critical_speed(pk).speed_kmh,
           "vck_free": critical_speed(pk, steering_free=True).speed_kmh}
    try:
        NLGParams(K_c=float("nan"))
        res["error"] = None
    except ValueError as e:
        res["error"] = str(e)
    x = np.array([[1e-3, 2e-3, -0.05, 0.4, 2e-4]])
    arrays = {"coefk": pack_coefficients(pk), "Ak": state_matrix(pk, V),
              "Ak_free": state_matrix(pk, V, steering_free=True),
              "eq": equilibrium_accel(x, pack_coefficients(pk), np.array([V]), np.array([pk.C_Sh]))[0],
              "deriv": derivative(x[0], pk, V)}
    runs = {"sim0": p0, "simk": pk, "lin": pk.replace(theta_fp=0.0), "free": pk.replace(theta_fp=0.0, Omega=0.0)}
    for name, p in runs.items():
        r = simulate(p, V, 0.06)
        arrays[name] = np.stack([r.t, r.y, r.theta, r.y_dot, r.theta_dot, r.Delta, r.hub_accel])
    np.savez(out, **arrays)
    print(json.dumps(res))
""")


def _state_matrix_with_k_c(p: NLGParams, V: float, k_c: float, *, steering_free: bool = False) -> NDArray[Any]:
    """The state matrix of eqs. (1)-(5) with + k_c theta in eq. (2), written out here with numpy."""
    A = _state_matrix_with_k_y(p, V, 0.0, steering_free=steering_free)
    Mi = np.linalg.inv(np.array([[p.m, p.m * p.L_cg], [p.m * p.L_cg, p.I]]))
    A[2:4, 1] -= Mi[:, 1] * k_c  # -M^-1 [0, k_c]^T theta
    return A


def _hub_from_equilibrium(p: NLGParams, V: float, k_c: float, X: NDArray[Any]) -> NDArray[Any]:
    """y'' + L theta'' solving eqs. (1)-(5) (with + k_c theta in eq. 2) at recorded states X
    (rows y, theta, y', theta', Delta), written out here with numpy."""
    y, th, vy, vt, D = X
    FN = p.K_Delta * D + p.C_Delta * (V * th + vy + p.L * vt)
    r1 = -(p.C_S * vy + p.K_S * y + FN)
    r2 = -((p.C_theta + p.C_Sh) * vt + p.K_theta * (th - np.clip(th, -p.theta_fp, p.theta_fp)) + k_c * th + p.L * FN)
    ay, at = np.linalg.solve(np.array([[p.m, p.m * p.L_cg], [p.m * p.L_cg, p.I]]), np.stack([r1, r2]))
    return np.asarray(ay + p.L * at)


@pytest.mark.slow
def test_recipe_add_a_physics_parameter_with_a_new_coefficient(tmp_path: Path) -> None:
    """Physics-parameter recipe for a new packed coefficient: params.py, layout.py, model.py
    AND newmark.py (four files); default bit-identical, the new term in the linear model, in
    the equilibrium accelerations and in the Newmark step maps (against expm of the state matrix)."""
    from scipy.linalg import expm

    pkg, env = _copy_package(tmp_path)
    _edit(pkg / "physics" / "params.py", _COEF_PARAMS)
    _edit(pkg / "physics" / "layout.py", _COEF_LAYOUT)
    _edit(pkg / "physics" / "model.py", _COEF_MODEL)
    _edit(pkg / "physics" / "newmark.py", _COEF_NEWMARK)
    npz = tmp_path / "probe.npz"
    got = _run(_COEF_PROBE, env, tmp_path, repr(_K_C), repr(_V_SIM), str(npz))
    a = np.load(npz)
    p0 = NLGParams(theta_fp=5e-4)

    assert "| `K_c` | K_c | N m/rad | 0 |" in got["table"]
    assert got["error"] is not None and "NLGParams.K_c = nan N m/rad is out of range" in got["error"]
    # default: the free-play simulation is bit-identical to the unmodified package's
    ref = simulate(p0, _V_SIM, 0.06)
    np.testing.assert_array_equal(a["sim0"], np.stack([ref.t, ref.y, ref.theta, ref.y_dot, ref.theta_dot, ref.Delta,
                                                       ref.hub_accel]))
    assert not np.array_equal(a["simk"][1:], a["sim0"][1:])
    # the new column, the linear model and its critical speeds
    np.testing.assert_array_equal(a["coefk"][0, :-1], pack_coefficients(p0)[0])
    assert a["coefk"][0, -1] == _K_C
    np.testing.assert_allclose(a["Ak"], _state_matrix_with_k_c(p0, _V_SIM, _K_C), rtol=1e-14, atol=1e-9)
    np.testing.assert_allclose(a["Ak_free"], _state_matrix_with_k_c(p0, _V_SIM, _K_C, steering_free=True),
                               rtol=1e-14, atol=1e-9)

    def crit(steering_free: bool) -> float:
        def g(v_kmh: float) -> float:
            A = _state_matrix_with_k_c(p0, v_kmh * KMH, _K_C, steering_free=steering_free)
            return float(np.linalg.eigvals(A).real.max())

        vs = np.arange(1.0, 1000.0, 1.0)
        i = int(np.argmax([g(v) >= 0.0 for v in vs]))
        return float(brentq(g, vs[i - 1], vs[i], xtol=1e-6))

    assert got["vck"] == pytest.approx(crit(False), abs=2e-3)
    assert got["vck_free"] == pytest.approx(crit(True), abs=2e-3)
    # newmark's equilibrium (window starts) agrees with model.derivative's accelerations
    np.testing.assert_allclose(a["eq"], a["deriv"][2:4], rtol=1e-12)
    # the step maps: every substep ends in exact equilibrium (eqs. 1-5 with K_c at the new state;
    # the recorded hub acceleration is the scheme's): in and out of the free play, steering free
    for name, p in (("simk", p0), ("lin", p0.replace(theta_fp=0.0)), ("free", p0.replace(theta_fp=0.0, Omega=0.0))):
        sim = a[name]
        scale = float(np.abs(sim[6]).max())
        assert np.abs(sim[6] - _hub_from_equilibrium(p, _V_SIM, _K_C, sim[1:6])).max() < 1e-9 * scale, name
        assert np.abs(sim[6] - _hub_from_equilibrium(p, _V_SIM, 0.0, sim[1:6])).max() > 1e-3 * scale, name
    assert np.abs(a["simk"][2]).max() > 5 * p0.theta_fp  # (the free-play run leaves the gap)
    # and linear runs (theta_fp = 0: the outer-region update; K_theta = 0 too: the in-gap map)
    # follow exp(A t) x0 to the scheme's accuracy, far from the K_c = 0 model
    for name, kw in (("lin", {}), ("free", {"Omega": 0.0})):
        p = p0.replace(theta_fp=0.0, **kw)
        sim = a[name]
        x0 = paper_initial_state(p)
        t_end = float(sim[0, -1])
        want = expm(_state_matrix_with_k_c(p, _V_SIM, _K_C) * t_end) @ x0
        without = expm(_state_matrix_with_k_c(p, _V_SIM, 0.0) * t_end) @ x0
        got_x = sim[1:6, -1]
        scale = np.abs(sim[1:6]).max(axis=1)
        err = np.abs(got_x - want) / scale
        assert err.max() < 2e-3, (name, err)
        assert (np.abs(without - want) / scale).max() > 50 * err.max(), name


# ---------------------------------------------------------------------------- recipe: a controller
class SpeedProportionalController(Controller):
    """C_Sh = gain * V: a damper scheduled linearly with the forward speed (measures V only).

    Parameters
    ----------
    gain : float
        [N m s/rad per m/s], >= 0.
    config : ControllerConfig, optional
    """

    kind: ClassVar[str] = "mylaw"
    measures: ClassVar[tuple[str, ...]] = ("V",)

    def __init__(self, gain: float = 1.0, config: ControllerConfig | None = None) -> None:
        super().__init__(config)
        if not (math.isfinite(gain) and gain >= 0.0):
            raise ValueError(f"mylaw gain = {gain!r} N m s/rad per m/s must be >= 0")
        self.gain = float(gain)

    @property
    def spec(self) -> str:
        return f"mylaw:gain={self.gain:g}"

    def damping(self, phys: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        return self.gain * np.asarray(phys["V"], dtype=np.float64)


def test_recipe_add_a_controller(monkeypatch: pytest.MonkeyPatch) -> None:
    """Controller recipe: a Controller subclass and its CONTROLLER_KINDS entry; make_controller
    and evaluate then take its spec, and the evaluation reports what the law commands."""
    monkeypatch.setitem(CONTROLLER_KINDS, "mylaw", (SpeedProportionalController, ("gain",),
                                                    "mylaw[:gain=1]  (C_Sh = gain * V)"))
    c = make_controller("mylaw:gain=2.5")
    assert isinstance(c, SpeedProportionalController) and c.gain == 2.5
    assert make_controller(c.spec).spec == c.spec == "mylaw:gain=2.5"
    positional = make_controller("mylaw:3")  # positional, like passive:50
    assert isinstance(positional, SpeedProportionalController) and positional.gain == 3.0
    assert "mylaw[:gain=1]" in valid_specs()
    with pytest.raises(ValueError, match="has no parameter 'q'"):
        make_controller("mylaw:q=1")
    with pytest.raises(ValueError, match="must be >= 0"):
        make_controller("mylaw:gain=-1")
    assert float(c.c_sh(c.config.obs_codec.encode_state(np.zeros((1, 5)), np.array([20.0]), np.zeros(1)))[0]) \
        == pytest.approx(50.0, rel=1e-6)

    gain, v_kmh = 1.5, 100.0
    grid = EvalGrid(speeds_kmh=(v_kmh,), free_plays_rad=(5e-4,), ic_scales=(1.0,), t_end_s=0.5,
                    steady_window_s=0.25, passive_sweep=(50.0, 100.0, 200.0))
    spec = f"mylaw:gain={gain:g}"
    res = evaluate([spec, "passive:100"], grid=grid, traces=False)
    assert res.controllers == (spec, "passive:100") and res.specs[spec] == spec
    s = res.summaries[spec]
    # constant speed: the law commands gain * V on every step (through the float32 observation of V)
    assert s.mean_effort == pytest.approx(gain * v_kmh * KMH / res.c_max, rel=1e-5)
    assert res.summaries["passive:100"].mean_effort == pytest.approx(100.0 / res.c_max, rel=1e-12)
    rows = res.episodes.select(spec)
    assert len(rows) >= 1
    np.testing.assert_allclose(np.asarray(rows["mean_c_sh"], dtype=float), gain * v_kmh * KMH, rtol=1e-5)
