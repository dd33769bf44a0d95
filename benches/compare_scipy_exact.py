#!/usr/bin/env python3
"""SciPy baseline for the exact path: the damped three-hump EI (V = 5 %,
zeta = 0.2) solved with scipy.optimize.least_squares on the same 15 equations
inshape solves (sum of amplitudes, four zeros, three humps with V = limit and
d(V^2)/dw = 0, the middle hump pinned at the model frequency), started from
the same undamped Dolph-Chebyshev closed form, as a hand-written script would.

Run from the repository root:  python3 benches/compare_scipy_exact.py
It installs numpy and scipy with pip if they are missing, then times SciPy and
`cargo bench --bench exact` (the same problem) and prints both and the ratio.
"""
import math
import re
import subprocess
import sys
import time


def ensure(*packages):
    missing = []
    for p in packages:
        try:
            __import__(p)
        except ImportError:
            missing.append(p)
    if missing:
        subprocess.check_call([sys.executable, "-m", "pip", "install", "--quiet", *missing])


ensure("numpy", "scipy")
import numpy as np  # noqa: E402
from scipy.optimize import least_squares  # noqa: E402

LIMIT, ZETA, HUMPS = 0.05, 0.2, 3


def dolph(n, v):
    """Undamped n-hump EI: Dolph-Chebyshev amplitudes and feature ratios."""
    taps, order = n + 2, n + 1
    x0 = math.cosh(math.acosh(1.0 / v) / order)
    theta = 2 * np.pi * np.arange(taps) / taps
    cheb = np.polynomial.chebyshev.chebval(x0 * np.cos(theta / 2), [0] * order + [1])
    response = np.exp(0.5j * order * theta) * cheb
    amps = np.real(np.fft.ifft(response))
    amps /= amps.sum()
    feats = [2 / np.pi * math.acos(math.cos(j * np.pi / (2 * order)) / x0) for j in range(1, 2 * n + 2)]
    return amps, 0.5 * np.arange(taps), np.array(feats)


def q(amps, times, w, z):
    """Scaled residual Q and dQ/dw (docs/mathematics.md)."""
    u = z + 1j * math.sqrt(1 - z * z)
    b = u * times - z * times[-1]
    e = np.exp(w * b)
    return np.sum(amps * e), np.sum(amps * b * e)


def residual(x, pinned, zeta):
    n = HUMPS + 2
    amps, times = x[:n], np.concatenate(([0.0], x[n:2 * n - 1]))
    freqs = list(x[2 * n - 1:])
    freqs.insert(pinned, 1.0)
    out = [amps.sum() - 1.0]
    for j, r in enumerate(freqs):
        q0, q1 = q(amps, times, 2 * np.pi * r, zeta)
        if j % 2 == 0:  # zero
            out += [q0.real, q0.imag]
        else:  # hump
            out += [(abs(q0) ** 2 - LIMIT ** 2) / (2 * LIMIT), (np.conj(q0) * q1).real / LIMIT]
    return np.array(out)


def scipy_solve(steps):
    """Continuation in damping over `steps` equal steps, each warm-started.

    One step (a direct solve from the undamped design) lands on a spurious
    solution whose zeros coincide; ten steps follow the family like inshape.
    """
    amps, times, feats = dolph(HUMPS, LIMIT)
    pinned = HUMPS  # middle feature
    x = np.concatenate((amps, times[1:], np.delete(feats, pinned)))
    for k in range(1, steps + 1):
        sol = least_squares(residual, x, args=(pinned, ZETA * k / steps),
                            xtol=1e-15, ftol=1e-15, gtol=1e-15)
        x = sol.x
    return sol


def ordered(x):
    n = HUMPS + 2
    times = x[n:2 * n - 1]
    freqs = list(x[2 * n - 1:])
    freqs.insert(HUMPS, 1.0)
    return bool(np.all(np.diff(times) > 0) and np.all(np.diff(freqs) > 0))


def main():
    direct = scipy_solve(1)
    print(f"scipy direct from the undamped design: duration {direct.x[2 * (HUMPS + 2) - 2]:.5f} T, "
          f"features in order: {ordered(direct.x)} (a spurious solution when False)")
    sol = scipy_solve(10)
    res = np.max(np.abs(sol.fun))
    runs = 10
    start = time.perf_counter()
    for _ in range(runs):
        scipy_solve(10)
    scipy_s = (time.perf_counter() - start) / runs
    print(f"scipy least_squares, 10 continuation steps: {scipy_s * 1e6:.0f} us per solve, "
          f"residual {res:.2e}, duration {sol.x[2 * (HUMPS + 2) - 2]:.5f} T, "
          f"features in order: {ordered(sol.x)}")
    bench = subprocess.run(
        ["cargo", "bench", "--bench", "exact", "--", "three-hump"],
        capture_output=True, text=True, check=True)
    m = re.search(r"time:\s+\[\S+ \S+ (\S+) (\S+)", bench.stdout)
    if not m:
        print(bench.stdout)
        sys.exit("could not read the criterion output")
    value, unit = float(m.group(1)), m.group(2)
    inshape_s = value * {"ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}[unit]
    print(f"inshape (continuation + Newton): {inshape_s * 1e6:.1f} us per solve")
    print(f"ratio: inshape is {scipy_s / inshape_s:.0f} times faster")


if __name__ == "__main__":
    main()
