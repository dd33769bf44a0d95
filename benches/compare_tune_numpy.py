#!/usr/bin/env python3
"""NumPy baseline for benches/tune_design.rs: the fixed-family scan.

Written from the definitions in inshape's docs (`inshape::tune` module
documentation), not from any other implementation: for each of zv, mzv, ei,
2hump_ei, 3hump_ei at design damping 0.1, test frequencies from the family's
minimum to 149.8 Hz in 0.2 Hz steps, highest first; remaining vibrations (eq. 1
with the clock at the last impulse, hinge sum over bins <= 200 Hz with
threshold max/20, worst case over damping 0.075, 0.1, 0.15), smoothing at
5000 mm/s^2 and 5 mm/s, score, and the within- and across-family selection
rules. Vectorised over bins and dampings, one loop iteration per test
frequency. Prints the best time of several runs, the pick, and the speed ratio
when given the Rust time. Installs numpy with pip if it is missing.
"""

import argparse
import math
import time

from numpy_setup import numpy_module


np = numpy_module()

DAMPINGS = np.array([0.075, 0.1, 0.15])
V_TOL = 0.05
TABLE1_2H_T = [
    [0.49890, 0.16270, -0.54262, 6.16180],
    [0.99748, 0.18382, -1.58270, 8.17120],
    [1.49920, -0.09297, -0.28338, 1.85710],
]
TABLE1_2H_A = [
    [0.16054, 0.76699, 2.26560, -1.22750],
    [0.33911, 0.45081, -2.58080, 1.73650],
    [0.34089, -0.61533, -0.68765, 0.42261],
    [0.15997, -0.60246, 1.00280, -0.93145],
]
TABLE1_3H_T = [
    [0.49974, 0.23834, 0.44559, 12.4720],
    [0.99849, 0.29808, -2.36460, 23.3990],
    [1.49870, 0.10306, -2.01390, 17.0320],
    [1.99960, -0.28231, 0.61536, 5.40450],
]
TABLE1_3H_A = [
    [0.11275, 0.76632, 3.29160, -1.44380],
    [0.23698, 0.61164, -2.57850, 4.85220],
    [0.30008, -0.19062, -2.14560, 0.13744],
    [0.23775, -0.73297, 0.46885, -2.08650],
    [0.11244, -0.45439, 0.96382, -1.46000],
]


def cubic(m, z):
    return m[0] + z * (m[1] + z * (m[2] + z * m[3]))


def zv(f, z):
    df = math.sqrt(1 - z * z)
    k = math.exp(-z * math.pi / df)
    td = 1 / (f * df)
    return [1.0, k], [0.0, 0.5 * td]


def mzv(f, z):
    df = math.sqrt(1 - z * z)
    k = math.exp(-0.75 * z * math.pi / df)
    td = 1 / (f * df)
    a1 = 1 - 1 / math.sqrt(2)
    return [a1, (math.sqrt(2) - 1) * k, a1 * k * k], [0.0, 0.375 * td, 0.75 * td]


def ei(f, z):
    df = math.sqrt(1 - z * z)
    td = 1 / (f * df)
    v = V_TOL
    a1 = (0.24968 + 0.24961 * v) + ((0.80008 + 1.23328 * v) + (0.49599 + 3.17316 * v) * z) * z
    a3 = (0.25149 + 0.21474 * v) + ((-0.83249 + 1.41498 * v) + (0.85181 - 4.90094 * v) * z) * z
    a2 = 1 - a1 - a3
    t2 = 0.4999 + (
        ((0.46159 + 8.57843 * v) * v)
        + (((4.26169 - 108.644 * v) * v) + ((1.75601 + 336.989 * v) * v) * z) * z
    ) * z
    return [a1, a2, a3], [0.0, t2 * td, td]


def table1(times, amps):
    def build(f, z):
        return [cubic(m, z) for m in amps], [0.0] + [cubic(m, z) / f for m in times]

    return build


FAMILIES = [
    ("zv", zv, 21.0),
    ("mzv", mzv, 23.0),
    ("ei", ei, 29.0),
    ("2hump_ei", table1(TABLE1_2H_T, TABLE1_2H_A), 39.0),
    ("3hump_ei", table1(TABLE1_3H_T, TABLE1_3H_A), 48.0),
]


def remaining(a, t, omega, psd, thr, excess):
    """Worst case over DAMPINGS of the hinge-sum ratio of eq. 1 (last-impulse clock)."""
    a = np.asarray(a)
    t = np.asarray(t)
    z = DAMPINGS[:, None, None]
    w = omega[None, :, None]
    wd = w * np.sqrt(1 - z * z)
    decay = a * np.exp(-z * w * (t[-1] - t))
    re = (decay * np.cos(wd * t)).sum(axis=2)
    im = (decay * np.sin(wd * t)).sum(axis=2)
    v = np.sqrt(re * re + im * im) / a.sum()
    return (np.maximum(v * psd - thr, 0).sum(axis=1) / excess).max()


def smoothing(a, t, accel=5000.0, scv=5.0):
    a = np.asarray(a)
    t = np.asarray(t)
    s = a.sum()
    ts = (a * t).sum() / s
    d = t - ts
    late = d >= 0
    o90 = math.sqrt(2) * (a[late] * (scv + 0.5 * accel * d[late]) * d[late]).sum() / s
    o180 = (a * 0.5 * accel * d * d).sum() / s
    return max(o90, o180)


def score(sm, vib):
    return sm * (vib**1.5 + 0.2 * vib + 0.01)


def scan(freq, psd):
    keep = freq <= 200.0
    freq, psd = freq[keep], psd[keep]
    omega = 2 * math.pi * freq
    thr = psd.max() / 20
    excess = np.maximum(psd - thr, 0).sum()
    picks, everything = [], []
    for name, build, fmin in FAMILIES:
        n = 0
        while fmin + n * 0.2 < 150.0 - 1e-9:
            n += 1
        results = []
        for k in range(n - 1, -1, -1):
            f = fmin + k * 0.2
            a, t = build(f, 0.1)
            vib = remaining(a, t, omega, psd, thr, excess)
            sm = smoothing(a, t)
            results.append((name, f, vib, sm, score(sm, vib)))
        best = 0
        for i, r in enumerate(results):
            if r[2] < results[best][2]:
                best = i
        limit = results[best][2] * 1.1 + 0.0005
        sel = best
        for i in range(len(results) - 1, -1, -1):
            if results[i][2] < limit and results[i][4] < results[sel][4]:
                sel = i
        picks.append(results[sel])
        everything.extend(results)
    pick = None
    for c in picks:
        if (
            pick is None
            or c[4] * 1.2 < pick[4]
            or (c[4] * 1.05 < pick[4] and c[3] * 1.1 < pick[3])
        ):
            pick = c
    for r in everything:
        if r[2] < pick[2] and r[3] < pick[3]:
            pick = r
    if pick[0] == "zv":
        for c in picks:
            if c[0] != "zv" and c[2] * 1.1 < pick[2]:
                pick = c
                break
    return pick


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--spectrum", required=True, help="CSV with columns freq,psd")
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--rust-seconds", type=float)
    p.add_argument("--pick", help="the Rust pick as family@frequency, to compare")
    args = p.parse_args()
    data = np.loadtxt(args.spectrum, delimiter=",", skiprows=1)
    freq, psd = data[:, 0], data[:, 1]
    best = math.inf
    for _ in range(args.runs):
        start = time.perf_counter()
        pick = scan(freq, psd)
        best = min(best, time.perf_counter() - start)
    print(
        f"numpy fixed-family scan: {best * 1e3:.1f} ms (best of {args.runs}), "
        f"pick {pick[0]} at {pick[1]:.1f} Hz, vib {pick[2]:.6f}, smoothing {pick[3]:.6f}"
    )
    if args.pick:
        name, freq_s = args.pick.split("@")
        same = name == pick[0] and abs(float(freq_s) - pick[1]) < 1e-6
        print(f"same pick as Rust ({args.pick}): {'yes' if same else 'NO'}")
    if args.rust_seconds:
        print(f"Rust is {best / args.rust_seconds:.1f}x faster than NumPy")


if __name__ == "__main__":
    main()
