"""The validation report: :class:`Check`, :class:`ValidationReport` and the writers
(markdown table and report, ``validation.md`` / ``validation.json``)."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ..common import to_jsonable

__all__ = ["Check", "ValidationReport", "markdown_table", "markdown_report", "write_report"]


@dataclass(frozen=True)
class Check:
    """One comparison with the paper.

    Attributes
    ----------
    id : str
        Short identifier, e.g. ``"vcr_linear_50"``.
    group : str
        Section of the report.
    quantity : str
        What is compared (with its unit).
    paper : str
        What the paper reports ("-" if it does not).
    reference : str
        The independent implementation's value (docs/physics.md, the opening section).
    ours : str
        Our value, formatted.
    tolerance : str
        The pass criterion.
    passed : bool
        Verdict.
    value : float or None
        Our value as a number, when it is one.
    note : str
        Context (why the paper and the model differ, where they do).
    """

    id: str
    group: str
    quantity: str
    paper: str
    reference: str
    ours: str
    tolerance: str
    passed: bool
    value: float | None = None
    note: str = ""

    @property
    def verdict(self) -> str:
        """``"PASS"`` or ``"FAIL"``."""
        return "PASS" if self.passed else "FAIL"


@dataclass
class ValidationReport:
    """Result of :func:`run_validation`.

    Attributes
    ----------
    checks : list of Check
    figures : dict name -> str
        Paths of the written figures.
    timings_s : dict step -> float
        Wall time of each step [s].
    runtime_s : float
        Total wall time [s].
    settings : dict
        Simulated time, step, speed grid and the parameter set used.
    """

    checks: list[Check] = field(default_factory=list)
    figures: dict[str, str] = field(default_factory=dict)
    timings_s: dict[str, float] = field(default_factory=dict)
    runtime_s: float = 0.0
    settings: dict[str, Any] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        """True if every check passed."""
        return all(c.passed for c in self.checks)

    @property
    def n_failed(self) -> int:
        """Number of failed checks."""
        return sum(not c.passed for c in self.checks)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (non-finite numbers become None)."""
        checks = []
        for c in self.checks:
            d = asdict(c)
            d["verdict"] = c.verdict
            checks.append(d)
        return to_jsonable({
            "passed": self.passed,
            "n_checks": len(self.checks),
            "n_failed": self.n_failed,
            "runtime_s": self.runtime_s,
            "timings_s": self.timings_s,
            "settings": self.settings,
            "figures": self.figures,
            "checks": checks,
        })



def markdown_table(checks: list[Check]) -> str:
    """The checks as a GitHub markdown table, grouped by section."""
    lines: list[str] = []
    group = None
    hdr = "| # | check | paper | reference | ours | tolerance | verdict |\n|---|---|---|---|---|---|---|"
    for i, c in enumerate(checks, 1):
        if c.group != group:
            if group is not None:
                lines.append("")
            group = c.group
            lines.append(f"### {group}\n")
            lines.append(hdr)
        verdict = "**PASS**" if c.passed else "**FAIL**"
        cells = [str(i), c.quantity, c.paper, c.reference, c.ours, c.tolerance, verdict]
        lines.append("| " + " | ".join(x.replace("|", "\\|") for x in cells) + " |")
    return "\n".join(lines) + "\n"


def markdown_report(rep: ValidationReport) -> str:
    """Full markdown report: summary, the table, notes and the figure list."""
    n = len(rep.checks)
    status = "all checks PASS" if rep.passed else f"{rep.n_failed} of {n} checks FAIL"
    s = rep.settings
    out = [
        "# shimmy_env: reproduction of the paper's results",
        "",
        f"**{n - rep.n_failed}/{n} PASS** ({status}); runtime {rep.runtime_s:.1f} s.",
        "",
        "Paper: *Lateral Response of Nonlinear Nose-Wheel Landing Gear Models with Torsional Free Play*.",
        "\"reference\" is the value of the independent implementation described in docs/physics.md. "
        f"Time-domain runs: paper initial condition, dτ = {s.get('dtau', '')} "
        f"(dt = {s.get('dt_s', float('nan')):.3e} s), {s.get('t_end_s', '')} s simulated, metrics over the "
        "last 1 s; damping-ratio reading of C̄_S, C̄_θ. Speeds in km/h.",
        "",
        markdown_table(rep.checks),
    ]
    notes = [(i, c) for i, c in enumerate(rep.checks, 1) if c.note]
    if notes:
        out += ["## Notes", ""] + [f"- #{i} ({c.id}): {c.note}" for i, c in notes] + [""]
    if rep.figures:
        out += ["## Figures", ""] + [f"- {k}: `{Path(v).name}`" for k, v in rep.figures.items()] + [""]
    if rep.timings_s:
        out += ["## Timings", "", "| step | wall time [s] |", "|---|---|"]
        out += [f"| {k} | {v:.2f} |" for k, v in rep.timings_s.items()] + [""]
    return "\n".join(out)


def write_report(rep: ValidationReport, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``validation.md`` and ``validation.json`` into ``out_dir``; return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md = out / "validation.md"
    js = out / "validation.json"
    md.write_text(markdown_report(rep), encoding="utf-8")
    js.write_text(json.dumps(rep.to_dict(), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return md, js
