"""The GIL is released during solves, and Ctrl-C (KeyboardInterrupt)
interrupts a long design within a second."""

import _thread
import threading
import time

import pytest

import inshape
from conftest import LONG_SPEC, SPECS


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
    timer = threading.Timer(0.5, _thread.interrupt_main)
    start = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            inshape.design(LONG_SPEC, timeout=30.0)
    finally:
        timer.cancel()
    assert time.monotonic() - start < 1.5
    # The abandoned solve is cancelled too: within a few seconds the process
    # stops using CPU (left running, it would for the 30 s of its timeout).
    for _ in range(12):
        cpu = time.process_time()
        time.sleep(0.5)
        if time.process_time() - cpu < 0.02:
            break
    else:
        pytest.fail("the interrupted solve kept running")
    assert time.monotonic() - start < 8.0
