#!/usr/bin/env python3
"""NumPy baseline for benches/kernel.rs: V(w, zeta) of eq. 1 at 10^6 evenly
spaced frequencies for one shaper, the way one writes it with NumPy:

    b = u t - zeta t_n,   u = zeta + i sqrt(1 - zeta^2)
    V = | exp(outer(w, b)) @ A |

(one complex exponential per impulse and frequency, vectorised). Prints the
best time of several runs as `numpy_seconds <t>` and checks the sum of V
against the Rust checksum. Installs numpy with pip if it is missing.
"""

import argparse
import time

from numpy_setup import numpy_module


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--times", required=True)
    p.add_argument("--amplitudes", required=True)
    p.add_argument("--damping", type=float, required=True)
    p.add_argument("--start", type=float, required=True)
    p.add_argument("--step", type=float, required=True)
    p.add_argument("--points", type=int, default=1_000_000)
    p.add_argument("--checksum", type=float)
    p.add_argument("--runs", type=int, default=5)
    args = p.parse_args()
    np = numpy_module()
    t = np.array([float(x) for x in args.times.split(",")])
    a = np.array([float(x) for x in args.amplitudes.split(",")])
    z = args.damping
    u = complex(z, (1.0 - z * z) ** 0.5)
    b = u * t - z * t[-1]
    best = float("inf")
    for _ in range(args.runs):
        start = time.perf_counter()
        w = args.start + args.step * np.arange(args.points)
        v = np.abs(np.exp(np.outer(w, b)) @ a)
        best = min(best, time.perf_counter() - start)
    total = float(v.sum())
    if args.checksum is not None:
        rel = abs(total - args.checksum) / abs(args.checksum)
        status = "same" if rel < 1e-9 else "DIFFERENT"
        print(f"numpy {np.__version__}: checksum {total:.12e} ({status} as Rust, relative {rel:.1e})")
    print(f"numpy_seconds {best:.6f}")


if __name__ == "__main__":
    main()
