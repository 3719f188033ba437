"""Equations of the 3-DOF NLG lateral/torsional model with torsional free play.

Dimensional form (paper eqs. 1-5; the misprints of the nondimensional form are listed in
docs/physics.md, section "Reading of the paper: the equations")::

    m y'' + m L_cg theta'' + C_S y' + K_S y + F_N = 0                          (1)
    I theta'' + m L_cg y'' + (C_theta + C_Sh) theta' + M_theta(theta) + F_N L = 0  (2)
    M_theta = K_theta dz(theta), dz = 0 inside |theta| <= theta_fp,
              theta - sign(theta) theta_fp outside                          (3)
    F_N = K_Delta Delta + C_Delta Delta'                                    (4)
    Delta' = V theta + y' + L theta'           (no tire slip, Moreland point contact) (5)

The state vector used everywhere is ``x = [y, theta, y', theta', Delta]``: the tire
deflection Delta is first order (massless), so it is a state but not a Newmark unknown.

Symbol table
------------
=============  ==============  ============  =========================================
code name      paper symbol    unit          meaning
=============  ==============  ============  =========================================
``y``          y               m             strut lateral displacement
``theta``      θ               rad           wheel swivel (torsional) angle
``Delta``      Δ               m             tire contact-point lateral deflection
``V``          V               m/s           forward speed
``m``          m               kg            wheel-strut mass
``I``          I               kg m^2        inertia about the swivel axis
``I_cg``       I_cg            kg m^2        inertia about the c.g.
``L``          L               m             caster length (axle to swivel axis)
``L_cg``       L_cg            m             c.g. to swivel axis
``K_S``        K_S             N/m           strut lateral stiffness
``C_S``        C_S             N s/m         strut lateral damping
``K_theta``    K_θ             N m/rad       steering (torsional) stiffness
``C_theta``    C_θ             N m s/rad     torsional structural damping
``C_Sh``       C_Sh            N m s/rad     shimmy damper coefficient
``K_Delta``    K_Δ             N/m           tire lateral stiffness
``C_Delta``    C_Δ             N s/m         tire lateral damping
``theta_fp``   θ_fp            rad           torsional free play (dead-zone half width)
``F_N``        F_N             N             tire side force
``M_theta``    M_θ             N m           steering restoring moment
``omega_s``    ω_s             rad/s         sqrt(K_S/m), time scale (tau = omega_s t)
``Omega``      Ω               -             omega_theta / omega_s
=============  ==============  ============  =========================================

This module holds the equations once, as the matrices of the linear(ised) system and
the packed coefficient rows the numba integrator reads (column order in :mod:`.layout`);
:mod:`.newmark` writes the step of the same equations, :mod:`.drivers` advances them and
:mod:`.analysis` takes eigenvalues of the same matrices.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .layout import (
    COEF_INDEX,
    COEF_NAMES,
    N_COEF,
    N_STATE,
    QDOT,
    STATE_INDEX,
    STATE_NAMES,
    X_DELTA,
    X_THETA,
    X_THETADOT,
    X_Y,
    X_YDOT,
    Q,
)
from .params import NLGParams

__all__ = [
    "STATE_NAMES",
    "N_STATE",
    "STATE_INDEX",
    "COEF_NAMES",
    "N_COEF",
    "COEF_INDEX",
    "pack_coefficients",
    "paper_initial_state",
    "state_matrix",
    "dead_zone",
    "derivative",
    "hub_acceleration",
]


def pack_coefficients(params: NLGParams | Sequence[NLGParams], *, steering_free: bool = False) -> NDArray[np.float64]:
    """Pack parameters into the ``(B, N_COEF)`` float array the integrator reads.

    Parameters
    ----------
    params : NLGParams or sequence of NLGParams
        One parameter set (gives ``B = 1``) or one per batch element.
    steering_free : bool
        If true, ``K_theta`` is set to 0 (steering free, paper section III), keeping
        the structural damping ``C_theta``.

    Returns
    -------
    ndarray, shape (B, N_COEF)
        Column ``COEF_INDEX[name]`` holds the parameter ``name`` (SI units).
    """
    plist = [params] if isinstance(params, NLGParams) else list(params)
    out = np.empty((len(plist), N_COEF))
    for i, p in enumerate(plist):
        out[i] = [0.0 if (steering_free and n == "K_theta") else getattr(p, n) for n in COEF_NAMES]
    return out


def paper_initial_state(params: NLGParams, scale: float = 1.0) -> NDArray[np.float64]:
    """The paper's initial condition in SI units, times ``scale``.

    The paper starts from nondimensional rates dȳ/dτ = 0.02 and dθ/dτ = -0.02 with all
    else zero (docs/physics.md, section "Reading of the paper: the parameters"): y' = 0.02 L omega_s and
    theta' = -0.02 omega_s, i.e. 0.2356 m/s and -3.1416 rad/s for the baseline.
    """
    w = params.omega_s
    return scale * np.array([0.0, 0.0, 0.02 * params.L * w, -0.02 * w, 0.0])


def dead_zone(theta: ArrayLike, theta_fp: ArrayLike) -> NDArray[np.float64]:
    """Free-play dead zone dz(theta) of eq. (3): M_theta = K_theta dz(theta) [rad]."""
    th = np.asarray(theta, dtype=float)
    fp = np.asarray(theta_fp, dtype=float)
    return np.where(th > fp, th - fp, np.where(th < -fp, th + fp, 0.0))


def _matrices(params: NLGParams, V: float, C_Sh: float, K_theta: float) -> tuple[NDArray[np.float64], ...]:
    """Mass, damping and stiffness matrices of eqs. (1)-(2) with F_N eliminated.

    With Delta' from eq. (5) substituted into eq. (4), the tire force is
    ``F_N = K_Delta Delta + C_Delta (V theta + y' + L theta')``, acting on the
    generalised coordinates q = [y, theta] through the vector b = [1, L].
    """
    b = np.array([1.0, params.L])
    M = np.array([[params.m, params.m * params.L_cg], [params.m * params.L_cg, params.I]])
    C = np.diag([params.C_S, params.C_theta + C_Sh]) + params.C_Delta * np.outer(b, b)
    K = np.diag([params.K_S, K_theta]) + params.C_Delta * V * np.outer(b, [0.0, 1.0])
    return M, C, K, b


def state_matrix(
    params: NLGParams,
    V: float,
    *,
    C_Sh: float | None = None,
    steering_free: bool = False,
) -> NDArray[np.float64]:
    """State matrix A of the linear model, x' = A x, x = [y, theta, y', theta', Delta].

    Parameters
    ----------
    params : NLGParams
        Parameters (``theta_fp`` is ignored: this is the linear model).
    V : float
        Forward speed [m/s].
    C_Sh : float, optional
        Shimmy damper [N m s/rad]; default ``params.C_Sh``.
    steering_free : bool
        Use K_theta = 0: the linearisation inside the free-play gap.
    """
    c_sh = params.C_Sh if C_Sh is None else float(C_Sh)
    k_th = 0.0 if steering_free else params.K_theta
    M, C, K, b = _matrices(params, float(V), c_sh, k_th)
    Minv = np.linalg.inv(M)
    A = np.zeros((N_STATE, N_STATE))
    A[X_Y, X_YDOT] = 1.0
    A[X_THETA, X_THETADOT] = 1.0
    A[QDOT, Q] = -Minv @ K
    A[QDOT, QDOT] = -Minv @ C
    A[QDOT, X_DELTA] = -Minv @ (params.K_Delta * b)
    # eq. (5): Delta' = V theta + y' + L theta'
    A[X_DELTA, X_THETA] = V
    A[X_DELTA, X_YDOT] = 1.0
    A[X_DELTA, X_THETADOT] = params.L
    return A


def derivative(
    x: ArrayLike, params: NLGParams, V: float, C_Sh: float | None = None
) -> NDArray[np.float64]:
    """Right-hand side x' = f(x) of the nonlinear model, for one state (plain numpy).

    This is the reference form of eqs. (1)-(5) used by the analysis tools and tests
    (not the integrator's hot loop, which is written in :mod:`.newmark`).
    """
    x = np.asarray(x, dtype=float)
    c_sh = params.C_Sh if C_Sh is None else float(C_Sh)
    M, C, K0, b = _matrices(params, float(V), c_sh, 0.0)
    q, v, Delta = x[Q], x[QDOT], x[X_DELTA]  # q = [y, theta], v = q'
    M_theta = params.K_theta * float(dead_zone(q[1], params.theta_fp))
    force = C @ v + K0 @ q + np.array([0.0, M_theta]) + params.K_Delta * Delta * b
    a = np.linalg.solve(M, -force)
    out = np.empty(N_STATE)
    out[Q] = v
    out[QDOT] = a
    out[X_DELTA] = V * q[1] + v[0] + params.L * v[1]  # eq. (5)
    return out


def _hub(ay: float, at: float, L: float) -> float:
    """The hub-acceleration formula, y'' + L theta'' [m/s^2], written once.

    (The hub is the axle, a caster length L behind the swivel axis.)  Plain Python, so
    that :func:`hub_acceleration` and the simulation front ends evaluate it without
    numba; :func:`shimmy_env.physics.newmark.hub_accel` is this very function compiled
    for the kernels.
    """
    return ay + L * at


def hub_acceleration(
    x: ArrayLike, params: NLGParams, V: float, C_Sh: float | None = None
) -> float:
    """Lateral acceleration of the wheel hub, y'' + L theta'' [m/s^2], at state ``x``.

    Parameters
    ----------
    x : array_like, shape (5,)
        State ``[y, theta, y', theta', Delta]`` (SI).
    params : NLGParams
    V : float
        Forward speed [m/s].
    C_Sh : float, optional
        Damper [N m s/rad]; default ``params.C_Sh``.
    """
    d = derivative(x, params, V, C_Sh)
    # d = x': the y_dot and theta_dot entries of x' are y'' and theta''
    return float(_hub(d[X_YDOT], d[X_THETADOT], params.L))
