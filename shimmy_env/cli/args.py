"""Shared argument types and helpers of the ``shimmy-env`` subcommands.

* the parser class :class:`Parser` (errors raised as one-line :class:`UsageError`);
* argument types that name the option, its unit and range in their messages:
  :func:`real`, :func:`float_list` / :func:`parse_float_list`, :func:`seed_list` /
  :func:`parse_seed_list`, :func:`positive_int`, :func:`state_vector`, :func:`assignment`,
  :func:`json_object` (nesting limited, :func:`parse_json`);
* the one range convention of every list option: ``start:stop:step`` (and ``A:B`` for
  integers) includes both ends, :data:`RANGE_HELP` says so in each ``--help``; a range is
  counted before it is built (at most :data:`~shimmy_env.limits.MAX_LIST_VALUES` values);
  numbers are plain ASCII (Python's ``1_000`` and non-ASCII digits are refused);
* the shared option groups :func:`model_options` (``--preset``, ``--damping``, ``--param``)
  and :func:`integration_options` (``--dtau``, ``--t-end``), and :func:`params_from_args`;
* :class:`ProgressBar`, :func:`dump_json`, :func:`fmt`, :func:`one_line`, and
  :func:`join_negative_values` (``--opt -1e-3`` -> ``--opt=-1e-3``);
* guards that run before any work: :func:`add_no_limits` / :func:`check_cost` (``--no-limits``;
  the memory and work estimates of :mod:`shimmy_env.limits`), :func:`figure_path` (the file a
  ``--plot`` really writes), :func:`writable_dir` (an ``--out`` checked up front, by every
  command that writes one, before it computes), :func:`seed_int`, :func:`env_config` and
  :func:`evaluate_guard`.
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

from ..common import parse_int, plain_number, to_jsonable

__all__ = [
    "PROG",
    "UsageError",
    "Parser",
    "number",
    "real",
    "parse_float_list",
    "float_list",
    "parse_seed_list",
    "seed_list",
    "RANGE_HELP",
    "MAX_SPEED_KMH",
    "positive_int",
    "state_vector",
    "assignment",
    "json_object",
    "parse_json",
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
    "config_source",
    "evaluate_guard",
]

PROG = "shimmy-env"
#: The range convention of every list option, said in each one's ``--help``.
RANGE_HELP = "a range start:stop:step includes both ends"
#: Largest forward speed a command accepts [km/h]: the bound of EnvConfig.max_speed_kmh
#: (0, 2000] and critical-speed's default search limit.
MAX_SPEED_KMH = 2000.0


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
        if not plain_number(text):
            raise ValueError
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: {what} must be a number{unit}"
                                         + (" (no '_' in numbers)" if "_" in text else "")) from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: {what} must be finite")
    return x


def integer(text: str) -> int:
    """``text`` as an int (plain ASCII digits with an optional sign); ValueError otherwise
    (:func:`shimmy_env.common.parse_int`)."""
    return parse_int(text)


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


def _range_count(item: str, span: float, step: float) -> int:
    """Values of a range over ``span`` = stop - start by ``step`` (both ends included),
    counted before it is built; ArgumentTypeError past :data:`~shimmy_env.limits.MAX_LIST_VALUES`
    (an overflowing span or a tiny step included)."""
    from ..limits import MAX_LIST_VALUES

    q = span / step if math.isfinite(span) else math.inf
    if not q < MAX_LIST_VALUES:  # inf and nan included
        if not math.isfinite(q):
            n = "that many values are"
        else:
            n = f"{math.floor(q + 1e-9) + 1} values is" if q < 1e15 else f"{q:.3g} values is"
        raise argparse.ArgumentTypeError(f"invalid range {item!r}: {n} too many (max {MAX_LIST_VALUES})")
    return int(math.floor(q + 1e-9)) + 1


def parse_float_list(text: str, what: str = "value", unit: str = "", low: float | None = None,
                     high: float | None = None) -> list[float]:
    """Parse ``"a:b:step"`` ranges (both ends included: :data:`RANGE_HELP`) and comma lists,
    e.g. ``"10:100:10,150,200"``.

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
        Naming the bad item (also a list of more than
        :data:`~shimmy_env.limits.MAX_LIST_VALUES` values, refused before it is built).
    """
    from ..limits import MAX_LIST_VALUES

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
            n = _range_count(item, b - a, step)
            if len(out) + n > MAX_LIST_VALUES:
                raise argparse.ArgumentTypeError(f"invalid list {text!r}: more than {MAX_LIST_VALUES} values")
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
    conv.takes_ranges = True  # type: ignore[attr-defined]  # (the range-convention test finds them)
    return conv


def parse_seed_list(text: str, what: str = "seeds") -> list[int]:
    """Parse seeds: ``A:B`` (A, A+1, ..., B: both ends included, as every range of the
    command line), ``A:B:STEP`` and comma lists, e.g. ``"0:7"`` (8 seeds) or ``"0,3,7"``.

    Raises
    ------
    argparse.ArgumentTypeError
        Naming the bad item: not a whole number, a seed outside [0, :data:`MAX_SEED`], a
        seed twice, stop < start, or more than :data:`~shimmy_env.limits.MAX_LIST_VALUES`
        seeds (counted before the list is built).
    """
    from ..limits import MAX_LIST_VALUES

    out: list[int] = []
    items = [s.strip() for s in text.split(",")]
    if not text.strip() or any(not s for s in items):
        raise argparse.ArgumentTypeError(f"invalid list {text!r}: {what} needs comma-separated whole numbers or A:B")
    for item in items:
        parts = item.split(":")
        try:
            if len(parts) > 3:
                raise ValueError
            vals = [integer(x) for x in parts]
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid value {item!r}: {what} must be whole numbers, A:B (A ... B, "
                                             "both included) or A:B:STEP") from None
        if len(vals) == 1:
            out.append(vals[0])
        else:
            a, b = vals[0], vals[1]
            step = vals[2] if len(vals) == 3 else 1
            if step <= 0:
                raise argparse.ArgumentTypeError(f"invalid range {item!r}: step must be > 0")
            if b < a:
                raise argparse.ArgumentTypeError(f"invalid range {item!r}: stop must be >= start")
            n = (b - a) // step + 1
            if n > MAX_LIST_VALUES or len(out) + n > MAX_LIST_VALUES:
                raise argparse.ArgumentTypeError(f"invalid range {item!r}: {n} values is too many "
                                                 f"(max {MAX_LIST_VALUES})")
            out.extend(range(a, b + 1, step))
        if len(out) > MAX_LIST_VALUES:
            raise argparse.ArgumentTypeError(f"invalid list {text!r}: more than {MAX_LIST_VALUES} values")
    for v in out:
        if not 0 <= v <= MAX_SEED:
            raise argparse.ArgumentTypeError(f"invalid value {v} in {text!r}: a seed must be in [0, {MAX_SEED}]")
    if len(set(out)) != len(out):
        raise argparse.ArgumentTypeError(f"invalid list {text!r}: a seed is given twice")
    return out


def seed_list(what: str = "seeds") -> Any:
    """Argument type: :func:`parse_seed_list`."""
    def conv(text: str) -> list[int]:
        return parse_seed_list(text, what)

    conv.__name__ = what
    conv.takes_ranges = True  # type: ignore[attr-defined]
    return conv


def positive_int(text: str) -> int:
    """Argument type: an integer >= 1."""
    try:
        v = integer(text)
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


def _short(text: str, n: int = 60) -> str:
    """``repr(text)``, cut to about ``n`` characters (a long input in a one-line message)."""
    return repr(text) if len(text) <= n else repr(text[:n]) + f"... ({len(text)} characters)"


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object's members, a key given twice refused (``json.loads`` keeps the last)."""
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"the key {k!r} is given twice")
        out[k] = v
    return out


def parse_json(text: str, what: str = "JSON") -> Any:
    """Every JSON input of the command line: ``json.loads`` of ``text`` after
    :func:`shimmy_env.limits.check_nesting` (a deeper document would recurse past Python's
    stack), a key given twice in an object refused; ArgumentTypeError naming ``what``
    otherwise."""
    from ..limits import LimitError, check_nesting

    try:
        check_nesting(text, what)
        return json.loads(text, object_pairs_hook=_unique_keys)
    except LimitError as e:
        raise argparse.ArgumentTypeError(f"invalid JSON {_short(text)}: {e}") from None
    except (ValueError, RecursionError) as e:
        raise argparse.ArgumentTypeError(f"invalid JSON {_short(text)}: {e}") from None


def json_object(text: str) -> dict[str, Any]:
    """Argument type: a JSON object (:func:`parse_json`)."""
    d = parse_json(text)
    if not isinstance(d, dict):
        raise argparse.ArgumentTypeError(f"invalid value {_short(text)}: must be a JSON object")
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


#: NLGParams fields that have an option of their own: ``--param NAME=...`` beside the option
#: is refused (one of the two would silently win).
PARAM_OPTIONS = {"damping": "--damping", "theta_fp": "--free-play", "C_Sh": "--c-sh"}


def params_from_args(args: argparse.Namespace, **fixed: Any) -> Any:
    """NLGParams from --preset, --damping, --param and the command's own options (``fixed``,
    None values ignored).

    A parameter given twice (``--param`` repeated, or ``--param`` beside its own option of
    :data:`PARAM_OPTIONS`) is a UsageError.
    """
    from ..physics import NLGParams, preset

    p = preset(args.preset)
    changes: dict[str, Any] = {}
    if getattr(args, "damping", None) is not None:
        changes["damping"] = args.damping
    names = {f.name for f in dataclasses.fields(NLGParams)}
    prog = f"{PROG} {args.command}"
    seen: set[str] = set()
    for name, value in getattr(args, "param", []):
        if name not in names:
            raise UsageError(f"{prog}: error: argument --param: unknown parameter {name!r} "
                             f"(choose from {', '.join(sorted(names))})")
        if name in seen:
            raise UsageError(f"{prog}: error: argument --param: {name} is given twice")
        seen.add(name)
        option = PARAM_OPTIONS.get(name)
        if option is not None and getattr(args, option[2:].replace("-", "_"), None) is not None:
            raise UsageError(f"{prog}: error: argument --param: {name} is also given by {option}; "
                             "give one of the two")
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
    """Progress (on stderr) over simulated seconds, as a ``progress(done_s, total_s)`` callback:
    :func:`shimmy_env.progress.progress_bar` (a bar on a terminal, a few lines otherwise)."""

    def __init__(self, desc: str) -> None:
        self.desc = desc
        self.bar: Any = None

    def __call__(self, done_s: float, total_s: float) -> None:
        if self.bar is None:
            from ..progress import progress_bar

            self.bar = progress_bar(float(total_s), self.desc, "s simulated", stream=sys.stderr,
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
    if text is None:
        return None
    if not text.strip():
        raise UsageError(f"{PROG} {args.command}: error: argument {option}: the file name is empty")
    p = Path(text)
    if p.is_dir() or text.endswith(("/", os.sep)):
        raise UsageError(f"{PROG} {args.command}: error: argument {option}: {text!r} is a directory; "
                         "give a file name such as run.png")
    return p if p.suffix else p.with_name(p.name + ".png")


def writable_dir(args: argparse.Namespace, option: str, text: str | Path) -> Path:
    """Create the directory ``text`` (``option`` names it) and check it can be written;
    UsageError otherwise (an empty name included: it would write into the current folder).

    Every command with an output folder calls it before it computes anything."""
    if not str(text).strip():
        raise UsageError(f"{PROG} {args.command}: error: argument {option}: the directory name is empty "
                         "(give . for the current folder)")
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
        v = integer(text)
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


def config_source(args: argparse.Namespace, text: str, option: str = "--config") -> None:
    """Check that ``text`` names a packaged config or a readable file before any work;
    UsageError otherwise (a name too long for the file system included)."""
    from ..resources import config_path

    try:
        config_path(text)
    except FileNotFoundError as e:
        raise UsageError(f"{PROG} {args.command}: error: argument {option}: {e}") from None
    except OSError as e:
        raise UsageError(f"{PROG} {args.command}: error: argument {option}: cannot read {_short(text)} "
                         f"({e.strerror or type(e).__name__})") from None


def evaluate_guard(args: argparse.Namespace, grid: Any, specs: list[str]) -> None:
    """Check the env arguments of ``grid`` and the cost of evaluating ``specs`` on it (with the
    passive sweep) before anything is built; UsageError otherwise."""
    from ..evaluation.grid import ENVELOPE_BLOCK_S
    from ..limits import evaluate_cost

    cfg = env_config(args, dict(grid.env_kwargs))
    T = cfg.control_period_s
    if T > ENVELOPE_BLOCK_S:  # the metrics' envelope blocks and steady window need several steps
        option = "--control-period" if getattr(args, "control_period", None) is not None else \
            "--env-kwargs control_period_s"
        raise UsageError(f"{PROG} {args.command}: error: argument {option}: invalid value {T:g}: the control period "
                         f"must be <= {ENVELOPE_BLOCK_S:g} s (the envelope block of the metrics, about one shimmy "
                         "period)")
    n_steps, _, block = grid.step_counts(T)
    n_ctrl = len(dict.fromkeys(specs)) + len(grid.sweep_values(cfg.c_min, cfg.c_max))
    check_cost(args, evaluate_cost(grid.n_points, n_ctrl, n_steps, cfg.n_sub, args.max_envs,
                                   n_blocks=n_steps // block,
                                   what=f"evaluate of {n_ctrl} controllers x {grid.n_points} episodes x {n_steps} "
                                        f"steps of {T:g} s"))
