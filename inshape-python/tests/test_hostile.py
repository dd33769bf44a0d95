"""Hostile inputs: each case runs in a process of its own, which must end
normally (no crash, no stack overflow), raise the documented class with its
code (or return what the case says), within 2 GB of memory. The bound is
enforced, not timed: every child runs under a 2 GiB address-space cap
(RLIMIT_AS), which bounds its resident memory (a case that needed more
would fail with MemoryError or die instead), and the peak resident set the
kernel reports for it (os.wait4; an upper bound, as it counts what this
process held when it forked) must stay below 2 GB."""

import json
import os
import resource
import subprocess
import sys
import textwrap

import pytest

from conftest import REPO

PEAK_RSS = 2 << 30
ADDRESS_SPACE = 2 << 30

# (id, code run after `import inshape, numpy as np, math`, the exception
# class name it must raise (None: it must return), and text its str() or
# code must hold).
CASES = [
    # Specs that once killed the process (stack overflow in the dict to TOML).
    ("dict 10000 deep", """
d = x = {}
for _ in range(10000):
    x["mode"] = {}; x = x["mode"]
inshape.design(d)""", "SpecError", "nested more than 32"),
    ("dict containing itself", """
r = {"mode": []}; r["mode"].append(r)
inshape.design(r)""", "SpecError", "contains itself"),
    ("list containing itself", """
l = []; l.append(l)
inshape.design({"mode": [{"frequency": 50.0}], "curve": {"humps": l}})""", "SpecError", "contains itself"),
    ("TOML array 10000 deep", 'inshape.design("x = " + "[" * 10000 + "]" * 10000)', "SpecError", "inshape::spec::syntax"),
    ("TOML inline tables 5000 deep", 'inshape.design("x = " + "{a=" * 5000 + "1" + "}" * 5000)', "SpecError", "inshape::spec::syntax"),
    ("a string that looks like a missing file", 'inshape.design("no/such/spec.toml")', "SpecError", "names no file"),
    ("a huge integer in a dict", 'inshape.design({"mode": [{"frequency": 2**4000}]})', "SpecError", "too large"),
    # Arguments out of range, in every function: one class.
    ("humps=-1", 'inshape.builtin("ei", 50.0, humps=-1)', "UsageError", "humps = -1"),
    ("humps=2**70", 'inshape.builtin("ei", 50.0, humps=2**70)', "UsageError", "humps = 1180591620717411303424"),
    ("humps=17", 'inshape.builtin("ei", 50.0, humps=17)', "UsageError", "more than the 16"),
    ("fit=-1", 'inshape.sweep("ei2", [0.0, 0.1], fit=-1)', "UsageError", "fit = -1"),
    ("damping=1.5 in builtin", 'inshape.builtin("zv", 50.0, 1.5)', "UsageError", "1.5 is outside [0, 1)"),
    ("damping=nan in vibration", 'inshape.vibration([0.0, 0.01], [0.5, 0.5], [50.0], float("nan"))', "UsageError", "damping"),
    ("timeout=-1", 'inshape.design("specs/zv.toml", timeout=-1)', "UsageError", "`timeout` = -1 is not"),
    ("timeout=1e300", 'inshape.builtin("zv", 50.0, timeout=1e300)', "UsageError", "`timeout` = 1e300 is not"),
    ("apply dt=0", 'inshape.builtin("zv", 50.0).apply(np.ones(3), 0.0)', "UsageError", "`dt` must be positive"),
    ("apply dt=2.5e-11", 'inshape.builtin("zv", 20.65).apply(np.ones(3), 2.5e-11)', "UsageError", "more than 16777216"),
    ("times with NaN", 'inshape.vibration([0.0, float("nan")], [0.5, 0.5], [50.0])', "UsageError", "times[1] is nan"),
    ("lengths differ", 'inshape.check("specs/zv.toml", [0.0, 0.01], [1.0])', "UsageError", "differ in length"),
    ("amplitudes of zero sum", 'inshape.Design.from_impulses([0.0, 0.01], [1.0, -1.0], frequency=50.0)', "UsageError", "sum to 0"),
    ("from_impulses without a mode", 'inshape.Design.from_impulses([0.0, 0.01], [0.5, 0.5])', "UsageError", "a spec or a frequency"),
    # Wrong types name their argument.
    ("frequency a string", 'inshape.builtin("zv", "fifty")', "TypeError", "frequency must be a real number, not str"),
    ("dt a string", 'inshape.builtin("zv", 50.0).apply(np.ones(3), "x")', "TypeError", "dt must be a real number, not str"),
    ("humps a float", 'inshape.builtin("ei", 50.0, humps=2.0)', "TypeError", "humps must be an integer, not float"),
    ("timeout a list", 'inshape.design("specs/zv.toml", timeout=[1])', "TypeError", "timeout must be a real number, not list"),
    # Simulations that would allocate gigabytes or report a meaningless residual.
    ("simulate dt = 1 s", 'inshape.simulate(inshape.builtin("zv", 1000.0), [(2 * math.pi * 50) ** 2], dt=1.0)', "UsageError", "longer than the whole simulated span"),
    ("simulate dt = 0.1 ms", 'inshape.simulate(inshape.builtin("zv", 1000.0), [(2 * math.pi * 50) ** 2], dt=1e-3)', "UsageError", "the smallest impulse spacing (0.0005 s)"),
    ("simulate dt = 2.5e-11", 'inshape.simulate(inshape.builtin("zv", 20.65), [1.3], dt=2.5e-11)', "UsageError", "samples requested"),
    ("simulate 2e7 samples", 'inshape.simulate(inshape.builtin("zv", 20.65), [1.3], command=np.zeros(20_000_000), dt=1e-4)', "UsageError", "samples requested"),
    # Tune data that cannot be used.
    ("tune dict without time", 'inshape.tune({"accel": np.ones(10)})', "InputError", 'needs "time"'),
    ("tune dict mixing kinds", 'inshape.tune({"time": np.arange(10.0), "psd": np.ones(10)})', "InputError", "mix"),
    ("tune one-bin spectrum", 'inshape.tune({"freq": [40.0], "psd": [1.0]}, axis="x")', "InputError", "inshape::tune::too_short"),
    ("tune PSD bin of 1e300", """
f = np.arange(1, 129) * 1.5625
psd = 1 / ((1 - (f / 45) ** 2) ** 2 + (0.2 * f / 45) ** 2)
psd[60] = 1e300
inshape.tune({"freq": f, "psd": psd}, axis="x")""", "InputError", "inshape::tune::number"),
    # What must still work.
    ("a string naming a spec file", 'print(len(inshape.design("specs/zv.toml")))', None, "2"),
]


def run_case(code):
    """Runs `code` in a fresh interpreter; returns (exit status, what it
    printed as JSON, peak resident bytes)."""
    script = textwrap.dedent(
        """
        import json, math, sys
        import numpy as np
        import inshape
        try:
        {body}
            print(json.dumps({{"raised": None}}))
        except BaseException as e:
            print(json.dumps({{"raised": type(e).__name__, "message": str(e), "code": getattr(e, "code", None)}}))
        """
    ).format(body=textwrap.indent(textwrap.dedent(code).strip(), "    "))

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))

    child = subprocess.Popen(
        [sys.executable, "-c", script], cwd=REPO, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, preexec_fn=cap,
    )
    out, err = child.stdout.read(), child.stderr.read()
    _, status, usage = os.wait4(child.pid, 0)
    child.returncode = os.waitstatus_to_exitcode(status)
    # Linux counts ru_maxrss in KiB.
    return child.returncode, out, err, usage.ru_maxrss * 1024


@pytest.mark.parametrize("code, raised, expect", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_hostile_input(code, raised, expect):
    status, out, err, peak = run_case(code)
    assert status == 0, f"the process died ({status}): {err[-2000:]}"
    lines = out.strip().splitlines()
    result = json.loads(lines[-1])
    assert result["raised"] == raised, f"{result} {err[-1000:]}"
    if raised is None:
        assert expect in lines[:-1], out
    else:
        assert expect in result["message"] or expect == result["code"], result
    assert peak < PEAK_RSS, f"peak resident memory {peak >> 20} MB"
