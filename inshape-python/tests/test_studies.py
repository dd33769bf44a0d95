"""sweep() and simulate(): arrays checked against the built-ins, the fit's
own polynomials, and eq. 1."""

import math

import numpy as np
import pytest

import inshape
from conftest import eq1


def test_sweep_rows_are_the_builtins_in_periods():
    dampings = [0.0, 0.05, 0.1, 0.15]
    s = inshape.sweep("ei2", dampings)
    assert s.family == "ei2" and s.limit == 0.05 and s.stopped is None and s.fit is None
    assert s.times.shape == (4, 4) and s.amplitudes.shape == (4, 4)
    np.testing.assert_array_equal(s.dampings, dampings)
    assert s.passed.dtype == np.bool_ and s.passed.all()
    assert (s.max_excess == 0).all()
    for row, zeta in enumerate(dampings):
        d = inshape.builtin("ei2", 1.0, zeta)  # 1 Hz: seconds are periods
        np.testing.assert_allclose(s.times[row], d.times, atol=1e-9)
        np.testing.assert_allclose(s.amplitudes[row], d.amplitudes, atol=1e-9)


def test_sweep_fit_reproduces_its_rows_within_its_stated_error():
    dampings = np.linspace(0.0, 0.2, 11)
    s = inshape.sweep("ei2", dampings, fit=3)
    f = s.fit
    assert f.degree == 3
    assert f.time_coefficients.shape == (3, 4) and f.amplitude_coefficients.shape == (4, 4)
    powers = dampings[:, None] ** np.arange(4)
    fitted_t = powers @ f.time_coefficients.T
    fitted_a = powers @ f.amplitude_coefficients.T
    assert np.abs(fitted_t - s.times[:, 1:]).max() <= f.max_time_error + 1e-15
    assert np.abs(fitted_a - s.amplitudes).max() <= f.max_amplitude_error + 1e-15
    assert 0 < f.max_time_error < 1e-2 and f.max_hump_excess is not None


def test_sweep_of_a_closed_form_and_its_errors():
    s = inshape.sweep("zvd", [0.0, 0.1])
    assert s.limit is None and s.times.shape == (2, 3)
    k = math.exp(-0.1 * math.pi / math.sqrt(1 - 0.01))
    np.testing.assert_allclose(s.amplitudes[1], np.array([1, 2 * k, k * k]) / (1 + k) ** 2, atol=1e-12)
    assert inshape.sweep("ei", [0.0], humps=3).times.shape == (1, 5)
    with pytest.raises(ValueError, match="limit"):
        inshape.sweep("zvd", [0.0], limit=0.05)
    with pytest.raises(ValueError, match="no damping"):
        inshape.sweep("ei2", [])
    with pytest.raises(ValueError):
        inshape.sweep("zv", [0.0], humps=2)


def test_simulate_residuals_follow_eq_1():
    # m x'' = k (u - x): the unit step shaped by a ZV for 1 rad/s leaves
    # V(sqrt(k/m), 0) of the unshaped unit residual (eq. 1).
    f0 = 1 / (2 * math.pi)
    d = inshape.builtin("zv", f0)
    k = np.array([1.0, 1.21, 1.44, 2.25])
    sim = inshape.simulate(d, k)
    v = eq1(d.times, d.amplitudes, np.sqrt(k) / (2 * math.pi))
    np.testing.assert_allclose(sim.residual, v, atol=2e-3)
    np.testing.assert_array_equal(sim.stiffness, k)
    assert sim.output.shape == (4, sim.time.shape[0]) and sim.command.shape == sim.time.shape
    assert sim.command[0] == 0.0 and sim.command[-1] == pytest.approx(1.0)
    assert sim.envelope > 0
    # Sampled commands and named ramps work; bad arguments are ValueErrors.
    ramp = inshape.simulate(d, [1.0], command="ramp", move_time=2 * math.pi)
    assert ramp.residual[0] < 1e-3
    samples = inshape.simulate(d, [1.0], command=np.linspace(0, 1, 100), dt=0.1)
    assert samples.residual.shape == (1,)
    with pytest.raises(ValueError):
        inshape.simulate(d, [0.0])
    with pytest.raises(ValueError):
        inshape.simulate(d, [1.0], mass=-1.0)
    with pytest.raises(ValueError):
        inshape.simulate(d, [1.0], command="jerk")
    with pytest.raises(TypeError):
        inshape.simulate(d, [1.0], command=[0.0, 1.0])


def test_simulate_refuses_a_step_too_coarse_for_the_plant_or_the_shaper():
    # ZV at 1000 Hz on a 50 Hz plant: dt = 1 s once returned a residual of
    # 2e-13 (the impulses merged and the plant's vibration aliased away).
    d = inshape.builtin("zv", 1000.0)
    k = [(2 * math.pi * 50) ** 2]
    for dt in (1.0, 1e-3, 2.5e-3):
        with pytest.raises(inshape.UsageError) as e:
            inshape.simulate(d, k, dt=dt)
        message = str(e.value)
        assert "a tenth of the shortest plant period (0.002 s)" in message
        assert "the smallest impulse spacing (0.0005 s)" in message
    with pytest.raises(inshape.UsageError, match="longer than the whole simulated span of 0.0405 s"):
        inshape.simulate(d, k, dt=1.0)
    # Within both bounds: V of eq. 1 at 50 Hz times what sampling the step
    # (a ramp over one step) leaves of it, sin(x) / x at x = w dt / 2.
    dt = 5e-4
    x = 2 * math.pi * 50 * dt / 2
    expect = eq1(d.times, d.amplitudes, [50.0])[0] * math.sin(x) / x
    assert inshape.simulate(d, k, dt=dt).residual[0] == pytest.approx(expect, abs=1e-6)
    # The default step follows both bounds by itself.
    assert inshape.simulate(d, k).residual[0] == pytest.approx(eq1(d.times, d.amplitudes, [50.0])[0], abs=1e-5)
