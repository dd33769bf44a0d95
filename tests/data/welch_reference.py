"""Reference numbers for tests/tune_input.rs (`welch_matches_scipy`).

Run once with NumPy and SciPy installed: `python3 tests/data/welch_reference.py`.
The signal is deterministic (no random numbers), so the test rebuilds it.
"""
import numpy as np
from scipy.signal import welch

fs = 3200.0
n = np.arange(10000)
x = (np.sin(2 * np.pi * 37.3 * n / fs)
     + 0.5 * np.sin(2 * np.pi * 123.4 * n / fs + 0.3)
     + 0.1 * (n % 7)
     + 9806.65)
# The reference workflow's window: NumPy's symmetric Kaiser window, beta = 6.
f, p = welch(x, fs=fs, window=np.kaiser(2048, 6.0), nperseg=2048, noverlap=1024,
             detrend="constant", scaling="density", return_onesided=True)
for k in [0, 1, 10, 23, 24, 25, 79, 300, 1023, 1024]:
    print(f"({k}, {float(p[k])!r}),")
