#!/usr/bin/env python3
"""NumPy baseline for benches/apply.rs: the shift-and-add of `Shaper::apply`.

Same rule as the Rust code: an impulse at t_i / dt = j + f samples is split
into weights (1 - f) at shift j and f at shift j + 1; before the command the
first sample is held, after it the last. Prints the best time of several runs
and million samples per second, and checks the result against the Rust
checksum. Installs numpy with pip if it is missing.
"""

import argparse
import sys
import time

from numpy_setup import numpy_module


def taps(times, amplitudes, dt):
    merged = {}
    for t, a in zip(times, amplitudes):
        position = t / dt
        whole = int(position // 1)
        frac = position - whole
        if 1.0 - frac < 1e-9:
            whole, frac = whole + 1, 0.0
        merged[whole] = merged.get(whole, 0.0) + a * (1.0 - frac)
        if frac > 1e-9:
            merged[whole + 1] = merged.get(whole + 1, 0.0) + a * frac
    return sorted(merged.items())


def apply(np, x, shifts):
    n = len(x)
    out = np.zeros(n + shifts[-1][0])
    for shift, weight in shifts:
        out[:shift] += weight * x[0]
        out[shift : shift + n] += weight * x
        out[shift + n :] += weight * x[-1]
    return out


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--samples", type=int, default=10_000_000)
    p.add_argument("--dt", type=float, default=1e-4)
    p.add_argument("--times", required=True)
    p.add_argument("--amplitudes", required=True)
    p.add_argument("--checksum", type=float)
    p.add_argument("--runs", type=int, default=10)
    args = p.parse_args()
    np = numpy_module()
    times = [float(v) for v in args.times.split(",")]
    amplitudes = [float(v) for v in args.amplitudes.split(",")]
    shifts = taps(times, amplitudes, args.dt)
    x = np.sin(np.arange(args.samples) * args.dt * 0.7)
    best = float("inf")
    for _ in range(args.runs):
        start = time.perf_counter()
        out = apply(np, x, shifts)
        best = min(best, time.perf_counter() - start)
    rate = args.samples / best / 1e6
    print(f"numpy {np.__version__}: shift-and-add of {args.samples} samples, "
          f"{len(times)} impulses ({len(shifts)} taps): best {best * 1e3:.1f} ms, "
          f"{rate:.0f} million samples/s")
    if args.checksum is not None:
        total = float(out.sum())
        ok = abs(total - args.checksum) <= 1e-9 * max(1.0, abs(args.checksum))
        print(f"numpy checksum {total:.12e} vs Rust {args.checksum:.12e}: "
              f"{'same' if ok else 'DIFFERENT'}")
        if not ok:
            sys.exit(1)


if __name__ == "__main__":
    main()
