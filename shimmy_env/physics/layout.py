"""Named columns of the physics' batched arrays: the one place their order is written.

Every batched array the physics reads or writes has a ``*_NAMES`` tuple (the column
order) and a ``*_INDEX`` dict (name -> column) derived from it:

==============  ==========================  ===========================================
names           array                       columns
==============  ==========================  ===========================================
STATE_NAMES     states ``x``, (B, 5)        y [m], theta [rad], y' [m/s],
                                            theta' [rad/s], Delta [m]
COEF_NAMES      packed coefficients, (B, 11) m, I, L, L_cg, K_S, C_S, K_theta, C_theta,
                                            K_Delta, C_Delta, theta_fp (SI, see
                                            :mod:`.model`)
ACC_NAMES       accelerations, (B, 2)       y'' [m/s^2], theta'' [rad/s^2]
STAT_NAMES      window statistics, (B, W, 5) max |y| [m], max |theta| [rad], max |Delta|
                                            [m], max |hub acceleration| [m/s^2],
                                            integral of theta'^2 dt [rad^2/s]
REC_NAMES       recorded samples, (B, R, 6) y, theta, y', theta', Delta, hub acceleration
==============  ==========================  ===========================================

The integer constants below (``X_THETA``, ``C_THETA_FP``, ...) are the same columns as
plain module-level ints, which numba kernels read as compile-time constants.
"""

from __future__ import annotations

__all__ = [
    "STATE_NAMES", "N_STATE", "STATE_INDEX", "COEF_NAMES", "N_COEF", "COEF_INDEX",
    "ACC_NAMES", "N_ACC", "ACC_INDEX", "STAT_NAMES", "N_STATS", "STAT_INDEX", "REC_NAMES", "N_REC",
    "REC_INDEX",
]


def _index(names: tuple[str, ...]) -> dict[str, int]:
    """``{name: column}`` of a names tuple."""
    return {n: i for i, n in enumerate(names)}


#: Entries of the state vector ``x``.
STATE_NAMES: tuple[str, ...] = ("y", "theta", "y_dot", "theta_dot", "Delta")
N_STATE = len(STATE_NAMES)
STATE_INDEX = _index(STATE_NAMES)

#: Columns of the packed coefficient array (:func:`shimmy_env.physics.pack_coefficients`).
COEF_NAMES: tuple[str, ...] = (
    "m", "I", "L", "L_cg", "K_S", "C_S", "K_theta", "C_theta", "K_Delta", "C_Delta", "theta_fp",
)
N_COEF = len(COEF_NAMES)
COEF_INDEX = _index(COEF_NAMES)

#: Columns of the accelerations array (``acc_out`` of :func:`shimmy_env.physics.run_windows`).
ACC_NAMES: tuple[str, ...] = ("y_ddot", "theta_ddot")
N_ACC = len(ACC_NAMES)
ACC_INDEX = _index(ACC_NAMES)

#: Channels of the per-window statistics array.
STAT_NAMES: tuple[str, ...] = ("y_absmax", "theta_absmax", "Delta_absmax", "hub_accel_absmax", "theta_dot_sq_int")
N_STATS = len(STAT_NAMES)
STAT_INDEX = _index(STAT_NAMES)

#: Channels of recorded samples.
REC_NAMES: tuple[str, ...] = ("y", "theta", "y_dot", "theta_dot", "Delta", "hub_accel")
N_REC = len(REC_NAMES)
REC_INDEX = _index(REC_NAMES)

# Columns as plain ints (numba compile-time constants).
X_Y, X_THETA, X_YDOT, X_THETADOT, X_DELTA = (STATE_INDEX[n] for n in STATE_NAMES)
#: The generalised coordinates q = [y, theta] and their rates q' within a state vector.
Q = slice(X_Y, X_THETA + 1)
QDOT = slice(X_YDOT, X_THETADOT + 1)
assert (X_Y, X_THETA, X_YDOT, X_THETADOT) == (0, 1, 2, 3)  # q then q', as the slices assume
A_Y, A_THETA = ACC_INDEX["y_ddot"], ACC_INDEX["theta_ddot"]
C_L = COEF_INDEX["L"]
C_THETA_FP = COEF_INDEX["theta_fp"]
S_Y, S_THETA, S_DELTA, S_HUB, S_THETADOT_SQ = (STAT_INDEX[n] for n in STAT_NAMES)
R_Y, R_THETA, R_YDOT, R_THETADOT, R_DELTA, R_HUB = (REC_INDEX[n] for n in REC_NAMES)
