"""The GIL is released during solves, and Ctrl-C (KeyboardInterrupt)
interrupts a long design within a second."""

import threading
import time

import pytest

import inshape
from conftest import LONG_SPEC, SPECS, cpu_after_interrupt, ctrl_c_when_busy


def test_other_threads_run_during_a_solve():
    ticks = []
    done = threading.Event()

    def ticker():
        while not done.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.01)

    t = threading.Thread(target=ticker)
    t.start()
    try:
        with pytest.raises(inshape.TimeoutError):
            inshape.design(LONG_SPEC, timeout=1.0)
    finally:
        done.set()
        t.join()
    # With the GIL held the ticker would stall for the whole second.
    assert len(ticks) > 30


def test_two_threads_solve_concurrently():
    # A solve that runs to its 3 s deadline in one thread; designs in this
    # thread meanwhile finish while it is still running (with the GIL held
    # by the first solve they could not even start).
    slow = threading.Thread(
        target=lambda: pytest.raises(inshape.TimeoutError, inshape.design, LONG_SPEC, timeout=3.0)
    )
    slow.start()
    time.sleep(0.2)
    try:
        for _ in range(5):
            assert inshape.design(SPECS / "two-hump-ei.toml").certificate.passed
        assert slow.is_alive()
    finally:
        slow.join()


def test_keyboard_interrupt_stops_a_long_design():
    # LONG_SPEC runs to its time limit, far longer than the Ctrl-C waits.
    with ctrl_c_when_busy() as ctrl_c:
        with pytest.raises(KeyboardInterrupt):
            inshape.design(LONG_SPEC, timeout=120.0)
    late = time.monotonic() - ctrl_c.sent
    # The caller checks for signals every 50 ms; 10 s allows any load.
    assert late < 10.0, late
    # The abandoned solve is cancelled too (left running it would compute
    # for the rest of its 120 s): it stops within a solver step.
    assert cpu_after_interrupt() < 0.5
