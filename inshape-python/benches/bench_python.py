"""Benchmarks of the Python package (run once, not part of the test suite).

1. inshape.vibration on 10^6 uniformly spaced frequencies for a 7-impulse
   shaper against the NumPy expression of eq. 1 (target: >= 10x faster).
2. The call overhead of inshape.builtin / inshape.design over the Rust calls
   they make (target: < 50 us), with the Rust times from
   `cargo run --release -p inshape-python --example design_overhead`.

    python inshape-python/benches/bench_python.py
"""

import pathlib
import subprocess
import sys
import timeit

import numpy as np

import inshape

REPO = pathlib.Path(__file__).resolve().parents[2]


def eq1_numpy(times, amplitudes, hz, zeta):
    w = 2.0 * np.pi * hz[:, None]
    wd = w * np.sqrt(1.0 - zeta * zeta)
    e = amplitudes * np.exp(zeta * w * (times - times[-1]))
    return np.hypot((e * np.cos(wd * times)).sum(axis=1), (e * np.sin(wd * times)).sum(axis=1))


def best(stmt, number, repeat=5):
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number


def vibration_benchmark():
    d = inshape.builtin("ei", 50.0, 0.1, humps=5)  # 7 impulses
    assert len(d) == 7
    t, a = d.times, d.amplitudes
    hz = np.linspace(0.0, 200.0, 1_000_000)
    ours = inshape.vibration(t, a, hz, 0.1)
    ref = eq1_numpy(t, a, hz, 0.1)
    err = float(np.abs(ours - ref).max())
    t_ours = best(lambda: inshape.vibration(t, a, hz, 0.1), 1)
    t_numpy = best(lambda: eq1_numpy(t, a, hz, 0.1), 1)
    print(f"vibration, 7 impulses, 1e6 uniform frequencies: inshape {t_ours * 1e3:.1f} ms, "
          f"NumPy eq. 1 {t_numpy * 1e3:.1f} ms, speed-up {t_numpy / t_ours:.1f}x, max |diff| {err:.1e}")


def overhead_benchmark():
    zv = best(lambda: inshape.builtin("zv", 50.0), 2000) * 1e6
    text = (REPO / "specs" / "two-hump-ei.toml").read_text()
    ei2 = best(lambda: inshape.design(text), 500) * 1e6
    def rejected():
        try:
            inshape.builtin("zv", -1.0)
        except inshape.UsageError:
            pass

    # Everything a call does besides the library's work: arguments, the
    # solver thread, the GIL hand-over, and here an exception object.
    reject = best(rejected, 5000) * 1e6
    print(f"python builtin zv: {zv:.2f} us")
    print(f"python design two-hump-ei (text): {ei2:.2f} us")
    rust = subprocess.run(
        ["cargo", "run", "--quiet", "--release", "-p", "inshape-python", "--example", "design_overhead"],
        cwd=REPO, capture_output=True, text=True, check=True,
    ).stdout
    print(rust, end="")
    values = [float(line.split(":")[1].split()[0]) for line in rust.splitlines()]
    print(f"python builtin zv at -1 Hz (rejected): {reject:.2f} us")
    print(f"differences: builtin zv {zv - values[0]:.2f} us, design {ei2 - values[1]:.2f} us, "
          f"rejected call {reject - values[2]:.2f} us (the per-call overhead)")


if __name__ == "__main__":
    print(sys.version.split()[0], "numpy", np.__version__)
    vibration_benchmark()
    overhead_benchmark()
