"""Benchmarks of the Python package (run once, not part of the test suite).

1. inshape.vibration on 10^6 frequencies for a 7-impulse shaper against the
   NumPy expression of eq. 1: evenly spaced ascending and descending,
   float32, scattered (random order) and scattered sorted (targets: >= 10x
   on the grids, >= 5x scattered), then how long a Ctrl-C takes to stop a
   long `vibration` and a long `Design.apply` (target: 0.2 s).
2. The call overhead of inshape.builtin / inshape.design over the Rust calls
   they make (target: < 50 us), with the Rust times from
   `cargo run --release -p inshape-python --example design_overhead`.

    python inshape-python/benches/bench_python.py
"""

import _thread
import pathlib
import signal
import subprocess
import sys
import threading
import time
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
    rng = np.random.default_rng(1)
    hz = np.linspace(0.0, 200.0, 1_000_000)
    scattered = rng.uniform(0.0, 200.0, 1_000_000)
    cases = [
        ("uniform ascending", hz),
        ("uniform descending", hz[::-1].copy()),
        ("uniform float32", hz.astype(np.float32)),
        ("scattered", scattered),
        ("scattered sorted", np.sort(scattered)),
    ]
    for name, f in cases:
        ours = inshape.vibration(t, a, f, 0.1)
        ref = eq1_numpy(t, a, f.astype(float), 0.1)
        err = float(np.abs(ours - ref).max())
        t_ours = best(lambda: inshape.vibration(t, a, f, 0.1), 1)
        t_numpy = best(lambda: eq1_numpy(t, a, f.astype(float), 0.1), 1)
        print(f"vibration, 7 impulses, 1e6 {name}: inshape {t_ours * 1e3:.1f} ms, "
              f"NumPy eq. 1 {t_numpy * 1e3:.1f} ms, speed-up {t_numpy / t_ours:.1f}x, "
              f"max |diff| {err:.1e}")


def interrupt_latency(call, after=0.3, repeat=5):
    """Seconds from a Ctrl-C sent `after` seconds into `call` until
    KeyboardInterrupt arrives, the largest of `repeat` runs."""
    worst = 0.0
    for _ in range(repeat):
        sent = []

        def interrupt():
            sent.append(time.monotonic())
            _thread.interrupt_main()

        timer = threading.Timer(after, interrupt)
        timer.start()
        try:
            call()
            raise AssertionError("the call ended before the interrupt")
        except KeyboardInterrupt:
            worst = max(worst, time.monotonic() - sent[0])
        finally:
            timer.cancel()
    return worst


def interrupt_benchmark():
    # A process started in the background inherits SIGINT ignored.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    n = 2000
    times, amplitudes = np.linspace(0.0, 1.0, n), np.full(n, 1.0 / n)
    hz = np.random.default_rng(3).uniform(0.0, 1e6, 1_000_000)
    v = interrupt_latency(lambda: inshape.vibration(times, amplitudes, hz, 0.05))
    d = inshape.builtin("ei", 50.0, 0.05, humps=16)
    command = np.ones(1 << 25)
    p = interrupt_latency(lambda: d.apply(command, 1.03e-4), after=0.1)
    print(f"Ctrl-C to KeyboardInterrupt, worst of 5: vibration {v * 1e3:.1f} ms, "
          f"apply {p * 1e3:.1f} ms")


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
    interrupt_benchmark()
    overhead_benchmark()
