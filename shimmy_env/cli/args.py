"""Shared argument types and helpers of the ``shimmy-env`` subcommands.

* the parser class :class:`Parser` (errors raised as one-line :class:`UsageError`);
* argument types that name the option, its unit and range in their messages:
  :func:`real`, :func:`float_list` / :func:`parse_float_list`, :func:`positive_int`,
  :func:`state_vector`, :func:`assignment`, :func:`json_object`;
* the shared option groups :func:`model_options` (``--preset``, ``--damping``, ``--param``)
  and :func:`integration_options` (``--dtau``, ``--t-end``), and :func:`params_from_args`;
* :class:`ProgressBar`, :func:`dump_json`, :func:`fmt`, :func:`one_line`, and
  :func:`join_negative_values` (``--opt -1e-3`` -> ``--opt=-1e-3``);
* guards that run before any work: :func:`add_no_limits` / :func:`check_cost` (``--no-limits``;
  the memory and work estimates of :mod:`shimmy_env.limits`), :func:`figure_path` (the file a
  ``--plot`` really writes), :func:`writable_dir` (an ``--out`` checked up front),
  :func:`seed_int`, :func:`env_config` and :func:`evaluate_guard`.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Any, NoReturn

from ..common import to_jsonable

__all__ = [
    "PROG",
    "UsageError",
    "Parser",
    "number",
    "real",
    "parse_float_list",
    "float_list",
    "positive_int",
    "state_vector",
    "assignment",
    "json_object",
    "model_options",
    "integration_options",
    "params_from_args",
    "ProgressBar",
    "dump_json",
    "fmt",
    "one_line",
    "join_negative_values",
    "add_no_limits",
    "check_cost",
    "figure_path",
    "writable_dir",
    "seed_int",
    "env_config",
    "evaluate_guard",
]

PROG = "shimmy-env"


class UsageError(Exception):
    """A bad command line (exit status 2)."""


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line, raised instead of printed with the usage."""

    def error(self, message: str) -> NoReturn:  # noqa: D102
        raise UsageError(f"{self.prog}: error: {message}")


# ---------------------------------------------------------------------- argument types
def number(text: str, what: str, unit: str) -> float:
    """``text`` as a finite float; ``what`` and ``unit`` (e.g. ``" [km/h]"``) name it in errors."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: {what} must be a number{unit}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: {what} must be finite")
    return x


def _range(low: float | None, high: float | None, strict: bool, u: str) -> str:
    """``">= low"``, ``"> low"`` or ``"in [low, high]"`` / ``"in (low, high]"``, with the unit."""
    if high is None:
        return f"{'>' if strict else '>='} {low:g}{u}"
    if low is None:
        return f"<= {high:g}{u}"
    return f"in {'(' if strict else '['}{low:g}, {high:g}]{u}"


def real(what: str, unit: str = "", low: float | None = None, strict: bool = False,
         high: float | None = None) -> Any:
    """Argument type: a finite float named ``what`` [``unit``], optionally bounded below
    (``>= low``, or ``> low`` if ``strict``) and above (``<= high``)."""
    u = f" [{unit}]" if unit else ""

    def conv(text: str) -> float:
        x = number(text, what, u)
        if (low is not None and (x <= low if strict else x < low)) or (high is not None and x > high):
            raise argparse.ArgumentTypeError(f"invalid value {text!r}: {what} must be {_range(low, high, strict, u)}")
        return x

    conv.__name__ = what  # argparse names the type in some messages
    return conv


def parse_float_list(text: str, what: str = "value", unit: str = "", low: float | None = None,
                     high: float | None = None) -> list[float]:
    """Parse ``"a:b:step"`` ranges (inclusive of ``b``) and comma lists, e.g. ``"10:100:10,150,200"``.

    Parameters
    ----------
    text : str
        Comma-separated items, each a number or an ``a:b:step`` range (step > 0, b >= a).
    what, unit : str
        Name and unit for error messages.
    low : float, optional
        Smallest allowed value (inclusive).
    high : float, optional
        Largest allowed value (inclusive).

    Returns
    -------
    list of float
        In the given order, duplicates kept.

    Raises
    ------
    argparse.ArgumentTypeError
        Naming the bad item.
    """
    u = f" [{unit}]" if unit else ""
    out: list[float] = []
    items = [s.strip() for s in text.split(",")]
    if not text.strip() or any(not s for s in items):
        raise argparse.ArgumentTypeError(f"invalid list {text!r}: {what} needs comma-separated numbers or a:b:step")
    for item in items:
        if ":" in item:
            parts = item.split(":")
            if len(parts) != 3:
                raise argparse.ArgumentTypeError(f"invalid range {item!r}: use start:stop:step")
            a, b, step = (number(p, what, u) for p in parts)
            if step <= 0:
                raise argparse.ArgumentTypeError(f"invalid range {item!r}: step must be > 0")
            if b < a:
                raise argparse.ArgumentTypeError(f"invalid range {item!r}: stop must be >= start")
            n = int(math.floor((b - a) / step + 1e-9)) + 1
            if n > 100_000:
                raise argparse.ArgumentTypeError(f"invalid range {item!r}: {n} values is too many (max 100000)")
            out.extend(float(f"{a + i * step:.12g}") for i in range(n))
        else:
            out.append(number(item, what, u))
    for x in out:
        if (low is not None and x < low) or (high is not None and x > high):
            raise argparse.ArgumentTypeError(
                f"invalid value {x:g} in {text!r}: {what} must be {_range(low, high, False, u)}")
    return out


def float_list(what: str, unit: str, low: float | None, high: float | None = None) -> Any:
    """Argument type: :func:`parse_float_list` with this name, unit and bounds (``high``
    optional)."""
    def conv(text: str) -> list[float]:
        return parse_float_list(text, what, unit, low, high)

    conv.__name__ = what
    return conv


def positive_int(text: str) -> int:
    """Argument type: an integer >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: must be an integer >= 1") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: must be an integer >= 1")
    return v


def state_vector(text: str) -> list[float]:
    """Argument type: the 5 state entries ``y,theta,ydot,thetadot,Delta`` (SI)."""
    parts = [s.strip() for s in text.split(",")]
    if len(parts) != 5:
        raise argparse.ArgumentTypeError(
            f"invalid value {text!r}: give 5 comma-separated numbers y,theta,ydot,thetadot,Delta (SI)")
    return [number(p, "initial-state entry", "") for p in parts]


def assignment(text: str) -> tuple[str, str]:
    """Argument type: ``NAME=VALUE`` -> ``(NAME, VALUE)``."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: use NAME=VALUE, e.g. K_S=5e5")
    return name.strip(), value.strip()


def json_object(text: str) -> dict[str, Any]:
    """Argument type: a JSON object."""
    try:
        d = json.loads(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"invalid JSON {text!r}: {e}") from None
    if not isinstance(d, dict):
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: must be a JSON object")
    return d


# ---------------------------------------------------------------------- shared option groups
def model_options() -> Parser:
    """Parent parser of the model options: ``--preset``, ``--damping``, ``--param NAME=VALUE``."""
    from ..physics import PRESETS

    common = Parser(add_help=False)
    g = common.add_argument_group("model")
    g.add_argument("--preset", choices=sorted(PRESETS), default="baseline",
                   help="starting parameter set (default: baseline = paper Table 1)")
    g.add_argument("--damping", choices=("ratio", "literal"), default=None,
                   help="reading of the nondimensional strut dampings: 'ratio' (default, reproduces the "
                        "paper) or 'literal' (eq. 6 as printed)")
    g.add_argument("--param", action="append", type=assignment, default=[], metavar="NAME=VALUE",
                   help="override any NLGParams field in SI units (repeatable), e.g. --param K_S=5e5")
    return common


def integration_options() -> Parser:
    """Parent parser of the integration options: ``--dtau``, ``--t-end`` [s]."""
    sim_common = Parser(add_help=False)
    g2 = sim_common.add_argument_group("integration")
    g2.add_argument("--dtau", type=real("dtau", "-", 1e-12), default=0.01,
                    help="nondimensional time step, tau = omega_s t (default 0.01, the paper's)")
    g2.add_argument("--t-end", type=real("t-end", "s", 0.0, strict=True), default=20.0,
                    help="simulated time per run [s] (default 20)")
    return sim_common


def params_from_args(args: argparse.Namespace, **fixed: Any) -> Any:
    """NLGParams from --preset, --damping, --param and the command's own options (``fixed``,
    None values ignored)."""
    from ..physics import NLGParams, preset

    p = preset(args.preset)
    changes: dict[str, Any] = {}
    if getattr(args, "damping", None) is not None:
        changes["damping"] = args.damping
    names = {f.name for f in dataclasses.fields(NLGParams)}
    prog = f"{PROG} {args.command}"
    for name, value in getattr(args, "param", []):
        if name not in names:
            raise UsageError(f"{prog}: error: argument --param: unknown parameter {name!r} "
                             f"(choose from {', '.join(sorted(names))})")
        if name == "damping":
            changes[name] = value
            continue
        try:
            changes[name] = number(value, f"--param {name}", "")
        except argparse.ArgumentTypeError as e:
            raise UsageError(f"{prog}: error: argument --param: {e}") from None
    changes.update({k: v for k, v in fixed.items() if v is not None})
    return p.replace(**changes) if changes else p


# ---------------------------------------------------------------------- output helpers
class ProgressBar:
    """tqdm bar (on stderr) over simulated seconds, as a ``progress(done_s, total_s)`` callback."""

    def __init__(self, desc: str) -> None:
        self.desc = desc
        self.bar: Any = None

    def __call__(self, done_s: float, total_s: float) -> None:
        if self.bar is None:
            from tqdm.auto import tqdm

            self.bar = tqdm(total=float(total_s), desc=self.desc, file=sys.stderr, leave=False,
                            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s simulated "
                                       "[{elapsed}<{remaining}]")
        self.bar.update(float(done_s) - self.bar.n)

    def close(self) -> None:
        """Close the bar (if it was opened)."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def dump_json(obj: Any) -> str:
    """``obj`` as indented JSON (:func:`shimmy_env.common.to_jsonable`: nan / inf -> null)."""
    return json.dumps(to_jsonable(obj), indent=2, allow_nan=False)


def fmt(x: float | None, spec: str = ".4g") -> str:
    """``x`` formatted, or ``"n/a"`` for None / non-finite."""
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def one_line(s: str) -> str:
    """``s`` with every run of whitespace (newlines included) collapsed to one space."""
    return " ".join(s.split())


def _looks_numeric(tok: str) -> bool:
    """True for ``-5``, ``-1e-3``, ``-inf``, ``-1,2`` or ``-10:0:5`` (a value, not an option)."""
    if not tok.startswith("-") or tok.startswith("--"):
        return False
    for part in tok.replace(":", ",").split(","):
        try:
            float(part)
        except ValueError:
            return False
    return True


def join_negative_values(argv: list[str]) -> list[str]:
    """Rewrite ``--opt -1e-3`` as ``--opt=-1e-3``.

    argparse takes a token that starts with ``-`` and is not a plain negative number
    (``-1e-3``, ``-inf``, ``-1,2``) for an option, and then reports "expected one
    argument" without naming the value; joined, the value reaches its validator, whose
    message names it.
    """
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if (tok.startswith("--") and "=" not in tok and i + 1 < len(argv) and _looks_numeric(argv[i + 1])):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


# ---------------------------------------------------------------------- guards (before any work)
def add_no_limits(parser: Any) -> None:
    """Add ``--no-limits`` to ``parser``."""
    parser.add_argument("--no-limits", action="store_true",
                        help="skip the memory and work estimates that refuse requests past this machine's memory "
                             "or the work budget (1e11 integrator substeps)")


def check_cost(args: argparse.Namespace, cost: Any) -> None:
    """:func:`shimmy_env.limits.check` for ``args.command``, unless ``--no-limits``."""
    from ..limits import LimitError, check

    try:
        check(cost, enabled=not getattr(args, "no_limits", False))
    except LimitError as e:
        raise UsageError(f"{PROG} {args.command}: error: {e}") from None


def figure_path(args: argparse.Namespace, option: str, text: str | None) -> Path | None:
    """The figure file of ``option`` (``--plot``): ``text`` with ``.png`` added when it has no
    extension; a directory is refused (UsageError)."""
    if not text:
        return None
    p = Path(text)
    if p.is_dir() or text.endswith(("/", os.sep)):
        raise UsageError(f"{PROG} {args.command}: error: argument {option}: {text!r} is a directory; "
                         "give a file name such as run.png")
    return p if p.suffix else p.with_name(p.name + ".png")


def writable_dir(args: argparse.Namespace, option: str, text: str | Path) -> Path:
    """Create the directory ``text`` (``option`` names it) and check it can be written;
    UsageError otherwise."""
    p = Path(text)
    try:
        p.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=p):
            pass
    except OSError as e:
        why = e.strerror or type(e).__name__
        raise UsageError(f"{PROG} {args.command}: error: argument {option}: cannot write to {str(p)!r} ({why})") \
            from None
    return p


#: Largest seed [-] (numpy's SeedSequence takes any int, but env seeds are seed + index and
#: must stay inside int64).
MAX_SEED = 2**32 - 1


def seed_int(text: str) -> int:
    """Argument type: a seed, an integer in [0, 2**32 - 1]."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: the seed must be an integer in "
                                         f"[0, {MAX_SEED}]") from None
    if not 0 <= v <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: the seed must be an integer in [0, {MAX_SEED}]")
    return v


def env_config(args: argparse.Namespace, env_kwargs: dict[str, Any], option: str = "--env-kwargs") -> Any:
    """The EnvConfig of ``env_kwargs`` (as the evaluation builds it); UsageError naming a bad key
    or value."""
    from ..envs.config import EnvConfig

    names = EnvConfig.field_names()
    for k in env_kwargs:
        if k not in names:
            hint = " (evaluate renders nothing; leave it out)" if k == "render_mode" else ""
            raise UsageError(f"{PROG} {args.command}: error: argument {option}: unknown env argument {k!r}{hint}; "
                             f"allowed: {', '.join(names)}")
    try:
        return EnvConfig(**env_kwargs)
    except (TypeError, ValueError, OverflowError) as e:
        raise UsageError(f"{PROG} {args.command}: error: argument {option}: {e}") from None


def evaluate_guard(args: argparse.Namespace, grid: Any, specs: list[str]) -> None:
    """Check the env arguments of ``grid`` and the cost of evaluating ``specs`` on it (with the
    passive sweep) before anything is built; UsageError otherwise."""
    from ..limits import evaluate_cost

    cfg = env_config(args, dict(grid.env_kwargs))
    T = cfg.control_period_s
    n_steps, _, block = grid.step_counts(T)
    n_ctrl = len(dict.fromkeys(specs)) + len(grid.sweep_values(cfg.c_min, cfg.c_max))
    check_cost(args, evaluate_cost(grid.n_points, n_ctrl, n_steps, cfg.n_sub, args.max_envs,
                                   n_blocks=n_steps // block,
                                   what=f"evaluate of {n_ctrl} controllers x {grid.n_points} episodes x {n_steps} "
                                        f"steps of {T:g} s"))
