"""Shared references for the tests: eq. 1 of Singhose, Porter & Singer
written directly in NumPy, and the repository's shipped specs."""

import os
import pathlib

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
