"""Damper laws outside the ramp family, on the realistic **tuning** grid.

The oracle ramp (:mod:`studies.ramp_tuning`) bounds what any choice of the ``ramp`` law's two
rates can reach: 0.901 x the least-effort ramp's effort, with hindsight per episode.  A law of
another form is not bound by it.  Three families here leave the ramp's form while measuring
only what the realistic sensors give (the encoder's theta and the gyro's theta'):

* **phase-gated** (:class:`GatedRamp`): the ramp's C_Sh above c_min is scaled by ``level`` in
  one phase of the swivel motion: outside ``"away"`` (theta theta' > 0, the swivel moving away
  from centre, where skyhook-like laws and the v0 policy damp hardest) or outside
  ``"toward"`` (theta theta' < 0);
* **envelope** (:class:`EnvelopeRamp`): the ramp of a peak-hold envelope of |theta'|,
  ``e_k = max(|theta'_k|, e_(k-1) exp(-T / tau))``, a law with memory of the rate's peaks;
* **shape** (:class:`ShapedRamp`): ``c_min + span * x ** power``, x the ramp's 0..1 fraction.

The rule, fixed before the sweep: a law that is LCO-free on every episode with a mean effort
<= :data:`PASS_FACTOR` x the least-effort ramp's (the effort target's margin) would be built
into :mod:`shimmy_env.control` and reported on the held-out grid.  None passes
(``studies/realistic_rounds/README.md``, "How far 10 % below the ramp is"), so the laws stay here;
their ``spec`` strings name them in results, and :func:`shimmy_env.control.make_controller`
does not know them.

``python -m studies.law_families run`` evaluates the sweep (:func:`sweep`, about 1 min on one
core) and writes ``studies/law_families/law_families.csv``;
``python -m studies.law_families [CSV]`` prints the study's block from it.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from shimmy_env.control.laws import RampController
from studies.common import law_metrics, read_csv_rows, study_main, write_csv_rows

DEFAULT = Path(__file__).resolve().parent / "law_families.csv"
ENV = "NLGShimmyRealistic-v0"
#: The reference: ``studies.ramp_tuning``'s least-effort pick.
REFERENCE = (0.02, 0.035)
#: A law passes at <= this x the reference's mean effort, LCO-free on every episode.
PASS_FACTOR = 0.9
COLUMNS = ("family", "law", "deadband", "saturation", "parameter", "lco_free_rate", "mean_effort",
           "peak_hub_accel_g")
FAMILIES = ("ramp", "gated", "envelope", "shape")


def carried_state(state: Any, episode_start: NDArray[np.bool_] | None, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """A stateful law's state for this step: zeros of ``shape`` at the first call (``state``
    None), else a copy of ``state`` with the rows of envs starting an episode cleared."""
    out = np.zeros(shape) if state is None else np.array(state, dtype=np.float64)
    if episode_start is not None:
        out[np.asarray(episode_start, dtype=bool).reshape(-1)] = 0.0
    return out


class GatedRamp(RampController):
    """The ramp law with its C_Sh above c_min scaled by ``level`` outside one phase.

    Parameters
    ----------
    phase : {"away", "toward"}
        Where the ramp acts in full: theta theta' > 0 (the swivel moving away from centre) or
        theta theta' < 0 (moving back).
    level : float
        Factor [-] in [0, 1] on the ramp's C_Sh - c_min in the other phase (1: the plain ramp).
    **kw
        :class:`~shimmy_env.control.RampController`'s arguments.
    """

    def __init__(self, phase: str, level: float, **kw: Any) -> None:
        super().__init__(**kw)
        if phase not in ("away", "toward"):
            raise ValueError(f"phase = {phase!r} must be 'away' or 'toward'")
        if not 0.0 <= level <= 1.0:
            raise ValueError(f"level = {level!r} must be in [0, 1]")
        self.phase, self.level = phase, float(level)
        self.measures = ("theta", "theta_dot")

    @property
    def spec(self) -> str:
        return f"gated:{self.phase},level={self.level:g},deadband={self.deadband:g},saturation={self.saturation:g}"

    def damping(self, phys: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        th, td = np.asarray(phys["theta"]), np.asarray(phys["theta_dot"])
        x = self.fraction(np.abs(td))
        full = th * td > 0.0 if self.phase == "away" else th * td < 0.0
        return self.low + (self.high - self.low) * x * np.where(full, 1.0, self.level)


class EnvelopeRamp(RampController):
    """The ramp law on a peak-hold envelope of |theta'| with decay time ``tau_s`` [s].

    ``e_k = max(|theta'_k|, e_(k-1) exp(-T / tau_s))``, T the control period [s]; the
    envelope restarts at 0 with every episode (``episode_start``).  The state is the envelope
    per env, passed through ``predict``'s ``state`` as SB3's recurrent policies do.
    """

    def __init__(self, tau_s: float, control_period_s: float, **kw: Any) -> None:
        super().__init__(**kw)
        if not (tau_s > 0.0 and control_period_s > 0.0):
            raise ValueError(f"tau_s = {tau_s!r} and control_period_s = {control_period_s!r} must be > 0")
        self.tau_s, self.decay = float(tau_s), math.exp(-control_period_s / tau_s)

    @property
    def spec(self) -> str:
        return f"envelope:tau_s={self.tau_s:g},deadband={self.deadband:g},saturation={self.saturation:g}"

    def predict(self, observation: Any, state: Any = None, episode_start: NDArray[np.bool_] | None = None,
                deterministic: bool = True) -> tuple[NDArray[np.float32], Any]:
        o = np.asarray(observation, dtype=np.float64)
        batch = o.reshape(1, -1) if o.ndim == 1 else o
        rate = np.abs(self.decode(batch)["theta_dot"])
        e = np.maximum(rate, carried_state(state, episode_start, (len(batch),)) * self.decay)
        a = self.action_from_c_sh(self.low + (self.high - self.low) * self.fraction(e))[:, None]
        return (a[0] if o.ndim == 1 else a), e


class ShapedRamp(RampController):
    """The ramp law with its 0..1 fraction x raised to ``power`` (> 0; 1: the plain ramp)."""

    def __init__(self, power: float, **kw: Any) -> None:
        super().__init__(**kw)
        if not power > 0.0:
            raise ValueError(f"power = {power!r} must be > 0")
        self.power = float(power)

    @property
    def spec(self) -> str:
        return f"shape:power={self.power:g},deadband={self.deadband:g},saturation={self.saturation:g}"

    def damping(self, phys: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        return self.low + (self.high - self.low) * self.fraction(np.abs(np.asarray(phys["theta_dot"]))) ** self.power


def sweep(config: Any, control_period_s: float) -> dict[str, tuple[str, float, float, str, RampController]]:
    """The swept laws: name -> (family, deadband, saturation, parameter, law)."""
    d0, s0 = REFERENCE
    out: dict[str, tuple[str, float, float, str, RampController]] = {
        "ramp": ("ramp", d0, s0, "", RampController(deadband=d0, saturation=s0, config=config))}
    for phase in ("away", "toward"):
        for level in (0.0, 0.25, 0.5, 0.75):
            law: RampController = GatedRamp(phase, level, deadband=d0, saturation=s0, config=config)
            out[law.spec] = ("gated", d0, s0, f"{phase}, level {level:g}", law)
    for d, s in ((0.02, 0.035), (0.03, 0.045), (0.04, 0.06), (0.05, 0.08)):
        for tau in (0.005, 0.02):
            law = EnvelopeRamp(tau, control_period_s, deadband=d, saturation=s, config=config)
            out[law.spec] = ("envelope", d, s, f"tau {tau * 1e3:g} ms", law)
    for power in (0.5, 2.0):
        for d, s in ((0.01, 0.035), (0.015, 0.035), (0.02, 0.035), (0.02, 0.045), (0.025, 0.04), (0.025, 0.05)):
            law = ShapedRamp(power, deadband=d, saturation=s, config=config)
            out[law.spec] = ("shape", d, s, f"power {power:g}", law)
    return out


def run(path: Path = DEFAULT, progress: bool = True) -> Path:
    """Evaluate :func:`sweep` on the realistic tuning grid and write the CSV."""
    from shimmy_env.evaluation import named_grid
    from shimmy_env.evaluation.rollout import probe

    grid = named_grid("tuning", env=ENV, passive_sweep=(200.0,))
    config, T, _ = probe(grid.env_kwargs)
    laws = sweep(config, T)
    metrics, _ = law_metrics({k: v[4] for k, v in laws.items()}, grid, progress=progress)
    rows = [{"family": fam, "law": name, "deadband": f"{d:g}", "saturation": f"{s:g}", "parameter": par,
             **{k: f"{v:.6g}" for k, v in metrics[name].items()}}
            for name, (fam, d, s, par, _) in laws.items()]
    return write_csv_rows(path, COLUMNS, rows)


def read_rows(path: Path = DEFAULT) -> list[dict[str, str]]:
    """The CSV rows, as written (strings)."""
    rows = read_csv_rows(path, COLUMNS)
    bad = sorted({r["family"] for r in rows} - set(FAMILIES))
    if bad:
        raise ValueError(f"{path}: unknown families {bad}; known: {list(FAMILIES)}")
    return rows


def reference_effort(rows: Sequence[Mapping[str, str]]) -> float:
    """The plain ramp's mean effort [-] (the one ``ramp`` row)."""
    ref = [r for r in rows if r["family"] == "ramp"]
    if len(ref) != 1:
        raise ValueError("the rows need exactly one 'ramp' row (the reference)")
    return float(ref[0]["mean_effort"])


def passing(rows: Sequence[Mapping[str, str]]) -> list[str]:
    """The laws other than the reference that pass the rule (LCO-free everywhere, effort <=
    :data:`PASS_FACTOR` x the reference's)."""
    bound = PASS_FACTOR * reference_effort(rows)
    return [r["law"] for r in rows if r["family"] != "ramp" and float(r["lco_free_rate"]) == 1.0
            and float(r["mean_effort"]) <= bound]


def families_table(rows: Sequence[Mapping[str, str]]) -> str:
    """The block of ``studies/realistic_rounds/README.md`` between ``<!-- law-families -->`` markers."""
    ref = reference_effort(rows)
    lines = ["| family | parameter | deadband, saturation [rad/s] | LCO-free | mean effort | × the ramp's | "
             "steady peak [g] |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        e = float(r["mean_effort"])
        lines.append(f"| {r['family']} | {r['parameter'] or '–'} | {float(r['deadband']):g}, "
                     f"{float(r['saturation']):g} | {float(r['lco_free_rate']):.1%} | {e:.3f} | {e / ref:.3f} | "
                     f"{float(r['peak_hub_accel_g']):.3g} |")
    return "\n".join(lines).replace("%", " %")


def _show(ns: argparse.Namespace) -> str:
    rows = read_rows(ns.csv)
    return (f"{families_table(rows)}\n\npassing the rule (LCO-free, effort <= {PASS_FACTOR:g} x the ramp's): "
            f"{', '.join(passing(rows)) or 'none'}")


def main(argv: list[str] | None = None) -> int:
    return study_main(argv, name="law_families", default=DEFAULT,
                      description="Print the study's law-families block from the CSV.",
                      run=lambda ns: run(ns.csv, progress=not ns.no_progress), show=_show)

