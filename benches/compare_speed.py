#!/usr/bin/env python3
"""The speed table of docs/performance.md in one run: whole `inshape`
processes against SciPy in-process, plus the absolute figures.

1. Damping sweep of the three-hump EI (V = 5 %), zeta = 0 .. 0.2 step 0.001
   (201 members): `inshape sweep --builtin ei3 --damping 0:0.2:0.001 --format
   json` (which certifies every member; midpoints are solved only with --fit)
   against `scipy.optimize.least_squares` on the same 15 equations
   (benches/compare_scipy_exact.py), each member warm-started from the one
   before, the first from the undamped Dolph-Chebyshev design.
2. Certified minimum-duration SI design, band [0.6, 1.4], V = 5 %, T/100:
   `inshape design` with `[solver] polish = false` (the grid problem)
   against the HiGHS bisection of benches/compare_scipy.py; then the
   default design, polished off the grid, on its own.
3. The same band on a 4000-point grid (step T/1000 up to 4 T, the most a
   spec may ask for; the answer uses about 1710 of them): `inshape design`,
   target under 1 s.
4. `inshape design --builtin ei2 --frequency 50 --damping 0.1` against
   `inshape --version` (process start-up alone), target within 0.5 ms.
5. Optionally (`--kernel`), `cargo bench --bench kernel`: 10^6 frequencies
   of V for a 7-impulse shaper against NumPy, target at least 20x.

Every time is the minimum over repeated runs (the machine is shared); the
load average is printed with the figures, and each line is followed by the
CPU times (user + system, all threads; SciPy's own process time), which a
loaded machine distorts less than wall-clock time. Run from anywhere:
    python3 benches/compare_speed.py [--repeat N] [--kernel]
numpy and scipy are installed with pip if missing.
"""

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import compare_scipy as si  # noqa: E402  (installs numpy and scipy if missing)
import compare_scipy_exact as exact  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import least_squares  # noqa: E402

ROOT = os.path.dirname(HERE)
FINE_STEP = 0.001  # periods: 4000 grid points up to the 4 T maximum


def load():
    return os.getloadavg()[0]


def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def best_wall(argv, repeat):
    """Minimum wall-clock time of `repeat` runs of a process, its stdout, and
    the minimum CPU time (user + system, all threads) of a run."""
    times, cpus, out = [], [], None
    for _ in range(repeat):
        start, cpu = time.perf_counter(), children_cpu()
        out = subprocess.run(argv, check=True, capture_output=True, text=True).stdout
        times.append(time.perf_counter() - start)
        cpus.append(children_cpu() - cpu)
    best_wall.cpu = min(cpus)
    return min(times), out


def scipy_sweep():
    """least_squares along zeta = 0 .. 0.2 in 201 members, each warm-started."""
    amps, times, feats = exact.dolph(exact.HUMPS, exact.LIMIT)
    pinned = exact.HUMPS
    x = np.concatenate((amps, times[1:], np.delete(feats, pinned)))
    durations = []
    for k in range(201):
        zeta = 0.001 * k
        sol = least_squares(exact.residual, x, args=(pinned, zeta),
                            xtol=1e-15, ftol=1e-15, gtol=1e-15)
        x = sol.x
        durations.append(x[2 * (exact.HUMPS + 2) - 2])
    return durations


def spec_file(text):
    f = tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False)
    f.write(text)
    f.close()
    return f.name


def row(name, scipy_s, inshape_s, target, scipy_cpu=None):
    """One line: wall times and their ratio; then the CPU times and theirs."""
    ratio = f"{scipy_s / inshape_s:7.1f}x" if scipy_s else "      -"
    scipy = f"{scipy_s * 1e3:9.1f} ms" if scipy_s else "           -"
    print(f"{name:44} {scipy} {inshape_s * 1e3:9.2f} ms {ratio}   target {target}   (load {load():.1f})")
    cpu = best_wall.cpu
    if scipy_cpu:
        print(f"{'  CPU time':44} {scipy_cpu * 1e3:9.1f} ms {cpu * 1e3:9.2f} ms {scipy_cpu / cpu:7.1f}x")
    else:
        print(f"{'  CPU time':44} {'-':>12} {cpu * 1e3:9.2f} ms")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--kernel", action="store_true", help="also run cargo bench --bench kernel")
    args = p.parse_args()
    exe = si.inshape_binary()
    print(f"uptime: {subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()}")
    print(f"{'workload':44} {'SciPy':>12} {'inshape':>12} {'ratio':>8}")

    # 1. Sweep.
    sweep_s, out = best_wall(
        [exe, "sweep", "--builtin", "ei3", "--damping", "0:0.2:0.001", "--format", "json"],
        args.repeat)
    rows = json.loads(out)["rows"]
    start, cpu = time.perf_counter(), time.process_time()
    durations = scipy_sweep()
    scipy_sweep_s, scipy_sweep_cpu = time.perf_counter() - start, time.process_time() - cpu
    # Same family: the durations agree member by member.
    gap = max(abs(r["impulses"][-1]["time"] - d) for r, d in zip(rows, durations))
    row(f"ei3 sweep, {len(rows)} dampings (duration gap {gap:.1e} T)", scipy_sweep_s, sweep_s,
        ">= 100x", scipy_sweep_cpu)

    # 2. SI design at T/100: the grid problem SciPy solves (polish off),
    # then the default design (polished off the grid) on its own.
    spec = spec_file(si.SPEC + "[solver]\npolish = false\n")
    try:
        si_s, out = best_wall([exe, "design", spec, "--format", "json"], 4 * args.repeat)
    finally:
        os.unlink(spec)
    start, cpu = time.perf_counter(), time.process_time()
    n, _, _ = si.scipy_bisection()
    scipy_si_s, scipy_si_cpu = time.perf_counter() - start, time.process_time() - cpu
    d = json.loads(out)
    row(f"SI design T/100 ({d['duration']:.2f} T vs {n * si.STEP:.2f} T)", scipy_si_s, si_s, ">= 150x",
        scipy_si_cpu)

    spec = spec_file(si.SPEC)
    try:
        polished_s, out = best_wall([exe, "design", spec, "--format", "json"], 4 * args.repeat)
    finally:
        os.unlink(spec)
    d = json.loads(out)
    row(f"SI design T/100, polished ({d['duration']:.4f} T)", None, polished_s, "-")

    # 3. SI design on a 4000-point grid.
    spec = spec_file(si.SPEC.replace(f"step = {si.STEP}", f"step = {FINE_STEP}"))
    try:
        fine_s, out = best_wall([exe, "design", spec, "--format", "json"], max(args.repeat // 2, 1))
    finally:
        os.unlink(spec)
    d = json.loads(out)
    points = round(d["duration"] * d["frequency"] / FINE_STEP)
    row(f"SI design T/1000, 4000-point grid ({points} used)", None, fine_s, "< 1000 ms")

    # 4. Whole-process design against start-up.
    version_s, _ = best_wall([exe, "--version"], 20 * args.repeat)
    row("inshape --version (start-up)", None, version_s, "-")
    design_s, _ = best_wall(
        [exe, "design", "--builtin", "ei2", "--frequency", "50", "--damping", "0.1"],
        20 * args.repeat)
    row("design --builtin ei2 50 Hz 10 % (process)", None, design_s,
        f"<= start-up + 0.5 ms (now +{(design_s - version_s) * 1e3:.2f} ms)")

    if args.kernel:
        bench = subprocess.run(["cargo", "bench", "--bench", "kernel"], cwd=ROOT,
                               capture_output=True, text=True, check=True)
        for line in bench.stdout.splitlines():
            if re.match(r"(numpy|inshape kernel)", line):
                print(line)


if __name__ == "__main__":
    main()
