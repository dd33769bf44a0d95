"""Shared references for the tests: eq. 1 of Singhose, Porter & Singer
written directly in NumPy, the repository's shipped specs, and Ctrl-C
pressed during a call."""

import contextlib
import os
import pathlib
import signal
import threading
import time

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
SPECS = REPO / "specs"


def eq1(times, amplitudes, frequencies_hz, damping=0.0):
    """Eq. 1: V = exp(-zeta w t_n) sqrt(C^2 + S^2), C and S the sums of
    A_i exp(zeta w t_i) cos / sin(w sqrt(1 - zeta^2) t_i); the exponentials are
    taken relative to t_n so nothing overflows."""
    t = np.asarray(times, dtype=float)
    a = np.asarray(amplitudes, dtype=float)
    w = 2.0 * np.pi * np.asarray(frequencies_hz, dtype=float)[:, None]
    wd = w * np.sqrt(1.0 - damping**2)
    e = a * np.exp(damping * w * (t - t[-1]))
    c = (e * np.cos(wd * t)).sum(axis=1)
    s = (e * np.sin(wd * t)).sum(axis=1)
    return np.hypot(c, s)


@pytest.fixture
def cli():
    """The inshape binary built by `cargo test --release` (test.sh runs it first)."""
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    binary = pathlib.Path(os.environ.get("INSHAPE_BIN", target / "release" / "inshape"))
    if not binary.exists():
        pytest.skip(f"no CLI binary at {binary} (run cargo build --release first)")
    return binary


# A band spec that takes far longer than any test waits (tens of seconds):
# a fine grid over a wide frequency and damping range.
LONG_SPEC = """
[[mode]]
frequency = 50.0
damping = 0.1

[[band]]
ratio = [0.3, 2.5]
limit = 0.02
damping = [0.0, 0.2]

[grid]
step = 0.002
max_duration = 6.0
"""


class CtrlC:
    """What `ctrl_c_when_busy` did: `sent` is the monotonic time of the
    Ctrl-C (None if the call ended first)."""

    sent = None


@contextlib.contextmanager
def ctrl_c_when_busy(cpu_seconds=0.4, patience=300.0):
    """Presses Ctrl-C (SIGINT to this process, as a terminal does) once the
    call inside the block has used `cpu_seconds` of CPU time, so the solve
    has surely started however slowly the machine schedules it (a wall-clock
    timer may fire before the call starts or after it ends).

    For the block, SIGINT raises KeyboardInterrupt once (what Python's own
    handler does): a process started in the background by a
    non-interactive shell, as CI may be, inherits SIGINT ignored, and then
    neither a real Ctrl-C nor `_thread.interrupt_main` reaches Python. A
    Ctrl-C that arrives after the block is ignored, so it cannot stop the
    test session."""
    state = CtrlC()
    armed = threading.Event()
    done = threading.Event()
    lock = threading.Lock()

    def handler(signum, frame):
        if armed.is_set():
            armed.clear()
            raise KeyboardInterrupt

    def press():
        start = time.process_time()
        deadline = time.monotonic() + patience
        while not done.wait(0.01) and time.monotonic() < deadline:
            if time.process_time() - start >= cpu_seconds:
                with lock:
                    if not done.is_set():
                        state.sent = time.monotonic()
                        armed.set()
                        os.kill(os.getpid(), signal.SIGINT)
                return

    previous = signal.signal(signal.SIGINT, handler)
    presser = threading.Thread(target=press, daemon=True)
    presser.start()
    try:
        yield state
    finally:
        with lock:
            done.set()
            armed.clear()
        presser.join()
        signal.signal(signal.SIGINT, previous)


def cpu_after_interrupt(window=1.0, patience=120.0):
    """CPU time (every thread of this process) used from now until a whole
    `window` of wall time passes with almost none: what an interrupted solve
    still computes before it notices its cancel flag. Counted in CPU time, not
    wall time, so a loaded machine does not change it."""
    start = time.process_time()
    deadline = time.monotonic() + patience
    while time.monotonic() < deadline:
        before = time.process_time()
        time.sleep(window)
        if time.process_time() - before < 0.02 * window:
            return time.process_time() - start
    return float("inf")
