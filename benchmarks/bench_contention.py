"""Does the default threading ever hurt?  Default-grid evaluation, default vs serial, quiet
and while another process keeps one core busy.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/bench_contention.py [--rounds 3] [--controllers LIST]

Each measurement runs in a fresh worker process (so the thread setting applies from the
start): the worker evaluates the controllers once untimed (loads or compiles the kernels)
and once timed, and reports the timed wall time.  "serial" sets
``SHIMMY_ENV_NUM_THREADS=1`` (:mod:`shimmy_env.physics.threads`); "default" leaves the
package's default policy in force.  The four cases (quiet/busy x default/serial) are
interleaved round by round, so slow drifts of a shared host hit them alike, and the
minimum over rounds is compared.  Prints the ratios ``default / serial`` (target under
contention: <= 1.1) and the quiet gain ``serial / default``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

WORKER = r"""
import json, sys, time
from shimmy_env.evaluation import evaluate
specs = sys.argv[1].split(",")
evaluate(specs)                      # untimed: kernels loaded / compiled, caches warm
t = time.perf_counter()
evaluate(specs)
print(json.dumps({"seconds": time.perf_counter() - t}))
"""

BUSY = "while True:\n    pass\n"


def _run(specs: str, serial: bool) -> float:
    env = dict(os.environ)
    env.pop("SHIMMY_ENV_NUM_THREADS", None)
    if serial:
        env["SHIMMY_ENV_NUM_THREADS"] = "1"
    out = subprocess.run([sys.executable, "-c", WORKER, specs], env=env, check=True, capture_output=True,
                         text=True).stdout
    return float(json.loads(out.strip().splitlines()[-1])["seconds"])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--controllers", default="passive:100,scheduled,onoff,clipped")
    args = ap.parse_args(argv)
    times: dict[tuple[str, str], list[float]] = {(ld, m): [] for ld in ("quiet", "busy") for m in ("default", "serial")}
    t0 = time.perf_counter()
    for r in range(args.rounds):
        for load in ("quiet", "busy"):
            hog = subprocess.Popen([sys.executable, "-c", BUSY]) if load == "busy" else None
            try:
                if hog is not None:
                    time.sleep(0.5)
                for mode in (("default", "serial") if r % 2 == 0 else ("serial", "default")):
                    times[(load, mode)].append(_run(args.controllers, mode == "serial"))
            finally:
                if hog is not None:
                    hog.kill()
                    hog.wait()
        print(f"round {r + 1}/{args.rounds}: " + ", ".join(f"{k[0]}/{k[1]} {v[-1]:.2f} s" for k, v in times.items()),
              flush=True)
    best = {k: min(v) for k, v in times.items()}
    print(f"\ndefault-grid evaluation of {args.controllers} ({args.rounds} rounds, min; total "
          f"{time.perf_counter() - t0:.0f} s; {os.cpu_count()} CPUs)")
    for k, v in times.items():
        print(f"  {k[0]:5s} {k[1]:7s}: min {best[k]:6.2f} s   all " + " ".join(f"{x:.2f}" for x in v))
    busy = best[("busy", "default")] / best[("busy", "serial")]
    quiet = best[("quiet", "serial")] / best[("quiet", "default")]
    print(f"under contention: default / serial = {busy:.3f}   (target <= 1.1)")
    print(f"quiet:            serial / default = {quiet:.3f}   (the default's gain when both cores are free)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
