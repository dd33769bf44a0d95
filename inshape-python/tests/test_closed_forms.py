"""Built-in families against the paper's closed forms, and eq. 1 / I(V)
against NumPy evaluations written here."""

import math

import numpy as np
import pytest

import inshape
from conftest import eq1


def k_factor(zeta):
    return math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta**2))


@pytest.mark.parametrize("zeta", [0.0, 0.05, 0.2])
def test_zv_and_zvd_match_their_closed_forms(zeta):
    f = 40.0
    td = 1.0 / (f * math.sqrt(1.0 - zeta**2))  # damped period
    k = k_factor(zeta)
    zv = inshape.builtin("zv", f, zeta)
    np.testing.assert_allclose(zv.times, [0.0, td / 2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(zv.amplitudes, [1 / (1 + k), k / (1 + k)], rtol=0, atol=1e-12)
    zvd = inshape.builtin("zvd", f, zeta)
    np.testing.assert_allclose(zvd.times, [0.0, td / 2, td], rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        zvd.amplitudes, np.array([1.0, 2 * k, k * k]) / (1 + k) ** 2, rtol=0, atol=1e-12
    )
    assert zv.method == "closed-form" and zv.frequency == f and zv.damping == zeta
    assert zv.duration == pytest.approx(td / 2, abs=1e-15)
    # Both vanish at the model frequency (eq. 1 evaluated here).
    assert eq1(zv.times, zv.amplitudes, [f], zeta)[0] < 1e-12
    assert eq1(zvd.times, zvd.amplitudes, [f], zeta)[0] < 1e-12


@pytest.mark.parametrize("limit", [0.03, 0.05, 0.1])
def test_ei_matches_eq_3(limit):
    # Undamped EI: A = ((1 + V)/4, (1 - V)/2, (1 + V)/4) at 0, T/2, T.
    d = inshape.builtin("ei", 10.0, limit=limit)
    np.testing.assert_allclose(d.times, [0.0, 0.05, 0.1], atol=1e-12)
    np.testing.assert_allclose(
        d.amplitudes, [(1 + limit) / 4, (1 - limit) / 2, (1 + limit) / 4], atol=1e-12
    )


@pytest.mark.parametrize("limit", [0.02, 0.05, 0.1])
def test_two_hump_ei_matches_eq_16(limit):
    # Eq. 16: X = (V^2 (sqrt(1 - V^2) + 1))^(1/3), A1 = (3X^2 + 2X + 3V^2)/(16X),
    # A2 = 1/2 - A1, A3 = A2, A4 = A1 at 0, T/2, T, 3T/2.
    x = (limit**2 * (math.sqrt(1 - limit**2) + 1)) ** (1 / 3)
    a1 = (3 * x * x + 2 * x + 3 * limit**2) / (16 * x)
    a2 = 0.5 - a1
    f = 25.0
    d = inshape.builtin("ei2", f, limit=limit)
    np.testing.assert_allclose(d.times, np.array([0, 0.5, 1.0, 1.5]) / f, atol=1e-12)
    np.testing.assert_allclose(d.amplitudes, [a1, a2, a2, a1], atol=1e-9)
    # Both humps reach exactly V: dense eq. 1 between the outermost zeros.
    zeros = [z.ratio for z in d.certificate.zeros]
    v = eq1(d.times, d.amplitudes, f * np.linspace(min(zeros), max(zeros), 20001))
    assert v.max() == pytest.approx(limit, abs=1e-6)
    for hump in d.certificate.humps:
        assert hump.value == pytest.approx(limit, abs=1e-9)


def test_damped_two_hump_ei_humps_reach_the_limit():
    d = inshape.builtin("ei2", 50.0, 0.1)
    assert d.method == "newton" and d.certificate.passed
    assert float(d.amplitudes.sum()) == pytest.approx(1.0, abs=1e-12)
    zeros = [z.ratio for z in d.certificate.zeros]
    ratios = np.linspace(min(zeros), max(zeros), 40001)
    v = eq1(d.times, d.amplitudes, 50.0 * ratios, 0.1)
    assert v.max() == pytest.approx(0.05, abs=1e-6)
    assert len(d.certificate.humps) == 2
    for hump in d.certificate.humps:
        assert hump.value == pytest.approx(0.05, abs=1e-9)
        assert eq1(d.times, d.amplitudes, [50.0 * hump.ratio], 0.1)[0] == pytest.approx(
            0.05, abs=1e-9
        )


@pytest.mark.parametrize("zeta", [0.0, 0.1, 0.3])
def test_vibration_is_eq_1(zeta):
    rng = np.random.default_rng(7)
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.001, 0.01, 6))])
    amplitudes = rng.uniform(-0.5, 1.0, 7)
    hz = np.linspace(0.0, 400.0, 5001)
    got = inshape.vibration(times, amplitudes, hz, zeta)
    assert got.dtype == np.float64 and got.shape == hz.shape
    np.testing.assert_allclose(got, eq1(times, amplitudes, hz, zeta), rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("zeta", [0.0, 0.1])
def test_uniform_and_scattered_frequencies_agree(zeta):
    # Evenly spaced frequencies go through the uniform-grid kernel, others
    # are evaluated one by one: both are eq. 1.
    d = inshape.builtin("ei", 80.0, zeta, humps=5)
    even = np.linspace(0.0, 2000.0, 100_001)
    scattered = even.copy()
    scattered[50_000] += 1e-6  # no longer evenly spaced
    fast = inshape.vibration(d, even)
    slow = inshape.vibration(d, scattered)
    np.testing.assert_allclose(np.delete(fast, 50_000), np.delete(slow, 50_000), rtol=0, atol=1e-13)
    np.testing.assert_allclose(fast, eq1(d.times, d.amplitudes, even, zeta), rtol=0, atol=1e-13)
    rng = np.random.default_rng(11)
    random = np.sort(rng.uniform(0.0, 2000.0, 5000))
    np.testing.assert_allclose(
        inshape.vibration(d, random), eq1(d.times, d.amplitudes, random, zeta), rtol=0, atol=1e-13
    )
    arange = np.arange(0.0, 500.0, 0.25)
    np.testing.assert_allclose(
        inshape.vibration(d, arange), eq1(d.times, d.amplitudes, arange, zeta), rtol=0, atol=1e-13
    )


def test_vibration_of_a_design_uses_its_damping():
    d = inshape.builtin("zvd", 30.0, 0.15)
    hz = [10.0, 30.0, 45.5]
    np.testing.assert_allclose(
        inshape.vibration(d, hz), eq1(d.times, d.amplitudes, hz, 0.15), atol=1e-14
    )
    np.testing.assert_allclose(
        inshape.vibration(d, hz, damping=0.0), eq1(d.times, d.amplitudes, hz, 0.0), atol=1e-14
    )
    np.testing.assert_allclose(
        inshape.vibration(d, frequencies=hz), inshape.vibration(d, hz), atol=0
    )


def test_insensitivity_matches_a_dense_scan():
    d = inshape.builtin("ei", 50.0, 0.0, limit=0.05)
    i = inshape.insensitivity(d, 0.05)
    ratios = np.linspace(0.5, 1.5, 200001)
    below = eq1(d.times, d.amplitudes, 50.0 * ratios) <= 0.05 + 1e-9
    # The contiguous run of `below` containing ratio 1.
    centre = np.searchsorted(ratios, 1.0)
    lo = centre
    while below[lo - 1]:
        lo -= 1
    hi = centre
    while below[hi + 1]:
        hi += 1
    step = ratios[1] - ratios[0]
    assert i.limit == 0.05
    assert i.low == pytest.approx(ratios[lo], abs=step)
    assert i.high == pytest.approx(ratios[hi], abs=step)
    assert i.width == pytest.approx(i.high - i.low, abs=1e-15)
    # The certificate's I(V) is the same measurement (on the shaper in periods).
    c = d.certificate.insensitivity
    assert (c.low, c.high) == pytest.approx((i.low, i.high), abs=1e-12)


def test_mzv_and_builtin_usage_errors():
    with pytest.raises(inshape.UsageError) as e:
        inshape.builtin("zvd", 50.0, limit=0.05)
    assert e.value.code == "inshape::usage"
    assert "EI family" in str(e.value) and e.value.hint
    assert isinstance(e.value, ValueError)
    with pytest.raises(ValueError, match="unknown built-in `nope`"):
        inshape.builtin("nope", 50.0)
    with pytest.raises(ValueError, match="applies to the `ei` built-in"):
        inshape.builtin("zv", 50.0, humps=3)
    with pytest.raises(ValueError, match="damping"):
        inshape.builtin("zv", 50.0, 1.0)
    with pytest.raises(ValueError, match="fit"):
        inshape.builtin("ei2", 50.0, fit="table2")
    assert len(inshape.builtin("ei", 50.0, humps=4)) == 6
    assert len(inshape.builtin("mzv", 50.0)) == 3
