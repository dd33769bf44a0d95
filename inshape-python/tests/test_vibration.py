"""`vibration` as NumPy users expect it: scalars and N-D arrays, frequencies
broadcast against dampings, every dtype and order of frequencies evaluated
as eq. 1 at exactly the values given, bad values refused, Ctrl-C honoured
(also by `Design.apply`)."""

import time

import numpy as np
import pytest

import inshape
from conftest import ctrl_c_when_busy, eq1

D = inshape.builtin("ei", 50.0, 0.1, humps=5)  # 7 impulses


def reference(hz, zeta):
    """Eq. 1 at every frequency of an N-D array (one damping)."""
    hz = np.asarray(hz, dtype=float)
    return eq1(D.times, D.amplitudes, hz.ravel(), zeta).reshape(hz.shape)


def test_scalars_give_a_float():
    v = inshape.vibration(D, 50.0)
    assert type(v) is float
    assert v == pytest.approx(reference([50.0], 0.1)[0], abs=1e-15)
    v = inshape.vibration(D.times, D.amplitudes, np.float32(35.0), 0.2)
    assert type(v) is float
    assert v == pytest.approx(eq1(D.times, D.amplitudes, [35.0], 0.2)[0], abs=1e-15)


def test_n_d_frequencies_keep_their_shape():
    hz = np.linspace(0.0, 150.0, 24).reshape(2, 3, 4)
    got = inshape.vibration(D, hz)
    assert got.shape == (2, 3, 4) and got.dtype == np.float64
    np.testing.assert_allclose(got, reference(hz, 0.1), rtol=0, atol=1e-14)
    # A Fortran-ordered view is read by its values, not its memory order.
    np.testing.assert_allclose(inshape.vibration(D, hz.T), reference(hz.T, 0.1), rtol=0, atol=1e-14)


def test_frequencies_broadcast_against_dampings():
    hz = np.array([[10.0], [50.0], [80.0]])
    zeta = np.array([0.0, 0.1, 0.3, 0.1])
    got = inshape.vibration(D, hz, zeta)
    assert got.shape == (3, 4)
    for j, z in enumerate(zeta):
        np.testing.assert_allclose(got[:, j], reference(hz[:, 0], z), rtol=0, atol=1e-14)
    # Positional and keyword damping, the array form, a scalar frequency.
    np.testing.assert_array_equal(inshape.vibration(D, hz, damping=zeta), got)
    np.testing.assert_array_equal(inshape.vibration(D.times, D.amplitudes, hz, zeta), got)
    row = inshape.vibration(D, 50.0, zeta)
    assert row.shape == (4,)
    np.testing.assert_allclose(row, got[1], rtol=0, atol=0)
    with pytest.raises(inshape.UsageError, match=r"shape \(2,\) and damping of shape \(3,\) do not broadcast"):
        inshape.vibration(D, [1.0, 2.0], [0.1, 0.2, 0.3])


def test_every_order_and_dtype_is_eq_1_at_the_given_values():
    hz = np.linspace(0.0, 400.0, 200_001)
    rng = np.random.default_rng(5)
    cases = {
        "ascending": hz,
        "descending": hz[::-1],
        "float32": hz.astype(np.float32),
        "float32 descending": hz[::-1].astype(np.float32),
        "scattered": rng.uniform(0.0, 400.0, 200_000),
        "scattered float32": rng.uniform(0.0, 400.0, 20_000).astype(np.float32),
        "few": np.array([120.0, 3.0, 50.0]),
        "integers": np.arange(0, 400, 3),
    }
    for name, values in cases.items():
        got = inshape.vibration(D, values)
        # Evaluated at the float32 values themselves, not a float64 grid near them.
        ref = reference(values.astype(float), 0.1)
        assert np.abs(got - ref).max() <= 1e-13, name


def test_bad_values_name_the_element():
    # Bad values are UsageErrors (ValueErrors), as in every other function.
    with pytest.raises(inshape.UsageError, match=r"frequencies\[0\] is -50.0 Hz.*at least 0"):
        inshape.vibration(D, [-50.0])
    with pytest.raises(inshape.UsageError, match=r"frequencies is -1.0 Hz"):
        inshape.vibration(D, -1.0)
    with pytest.raises(inshape.UsageError, match=r"frequencies\.flat\[3\] is inf Hz"):
        inshape.vibration(D, [[1.0, 2.0], [3.0, np.inf]])
    with pytest.raises(inshape.UsageError, match=r"frequencies\[1\] is nan"):
        inshape.vibration(D, np.array([1.0, np.nan], dtype=np.float32))
    with pytest.raises(inshape.UsageError, match=r"damping\[1\] is 1.0; every damping ratio must be in \[0, 1\)"):
        inshape.vibration(D, 50.0, [0.1, 1.0])
    with pytest.raises(inshape.UsageError, match=r"damping is -0.1"):
        inshape.vibration(D, 50.0, -0.1)
    with pytest.raises(TypeError, match="real numbers"):
        inshape.vibration(D, 50.0, ["a"])
    with pytest.raises(TypeError):
        inshape.vibration(D, [1.0], [0.1], 0.1)


def test_ctrl_c_stops_a_long_vibration_call():
    # 2000 impulses at 10^6 frequencies too sparse for the anchors: one exp
    # and sin_cos per impulse and point, minutes of work on any machine.
    n = 2000
    times = np.linspace(0.0, 1.0, n)
    amplitudes = np.full(n, 1.0 / n)
    hz = np.random.default_rng(3).uniform(0.0, 1e6, 1_000_000)
    with ctrl_c_when_busy(cpu_seconds=0.3) as ctrl_c:
        with pytest.raises(KeyboardInterrupt):
            inshape.vibration(times, amplitudes, hz, 0.05)
    # The bound is generous for a loaded machine; the 0.2 s figure is measured
    # by benches/bench_python.py.
    assert time.monotonic() - ctrl_c.sent < 2.0


def test_ctrl_c_stops_a_long_apply():
    # 2^24 samples through 36 taps (an 18-impulse EI between samples): the
    # copy and the shaping take well over 0.05 s of CPU on any machine.
    d = inshape.builtin("ei", 50.0, 0.05, humps=16)
    signal = np.ones(1 << 24)
    with ctrl_c_when_busy(cpu_seconds=0.05) as ctrl_c:
        with pytest.raises(KeyboardInterrupt):
            d.apply(signal, 1.03e-4)
    assert time.monotonic() - ctrl_c.sent < 2.0
