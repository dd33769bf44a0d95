"""NumPy for the benchmarks' comparison scripts, installed with pip if it is
missing (the scripts run from `cargo bench` on a machine that may not have
it)."""

import subprocess
import sys


def numpy_module():
    try:
        import numpy
    except ImportError:
        subprocess.run(
            [sys.executable, "-m", "pip", "install", "--quiet", "numpy"], check=True
        )
        import numpy
    return numpy
