#!/usr/bin/env python3
"""The continuous-time polish's cost: each band spec polished against its grid design.

For every shipped spec that designs on the band path, runs `inshape design
SPEC --format json` as shipped and with `[solver] polish = false` appended
(the grid-only design), the runs interleaved round by round so that a change
of the machine's speed touches both alike, and prints a Markdown table of the
medians, their ratio (issue 25's goal: at most 1.5x) and, with
`--instructions`, the callgrind instruction counts (all threads; independent
of the load) and their ratio. With `--baseline OTHER` a second binary's
polished design runs in the same rounds.

    python3 benches/polish_ratio.py [--bin target/release/inshape]
        [--runs 20] [--baseline OTHER_BIN] [--instructions]

Nothing here is asserted: the goal is read off the table.
"""

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from spec_times import instructions, load, run_once  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
# The shipped specs whose design is the band path's polished one.
BAND_SPECS = [
    "si-0.4",
    "si-0.8",
    "si-1.0",
    "damping-band",
    "skewed-band",
    "two-mode-band",
    "unity-band",
]


def grid_only(spec, directory):
    """A copy of `spec` with the polish off (a `[solver]` table of its own)."""
    text = spec.read_text()
    if "[solver]" in text:
        sys.exit(f"{spec} has a [solver] table already; add polish = false by hand")
    out = Path(directory) / spec.name
    out.write_text(text + "\n[solver]\npolish = false\n")
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bin", default=str(ROOT / "target/release/inshape"))
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--baseline", help="another binary, its polished design timed alongside")
    parser.add_argument("--instructions", action="store_true")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        cases = []
        for name in BAND_SPECS:
            spec = ROOT / "specs" / f"{name}.toml"
            cases.append((name, spec, grid_only(spec, tmp)))
        times = {(n, k): [] for n, _, _ in cases for k in ("polished", "grid", "baseline")}
        loads = []
        for _ in range(args.runs):
            loads.append(load())
            for name, spec, grid in cases:
                times[(name, "polished")].append(run_once(args.bin, spec)[0])
                times[(name, "grid")].append(run_once(args.bin, grid)[0])
                if args.baseline:
                    times[(name, "baseline")].append(run_once(args.baseline, spec)[0])
        loads.append(load())

        columns = ["spec", "polished median ms", "grid-only median ms", "ratio"]
        columns += ["baseline polished median ms"] if args.baseline else []
        columns += ["polished (M)", "grid-only (M)", "ratio"] if args.instructions else []
        print("| " + " | ".join(columns) + " |")
        print("|" + "---|" * len(columns))
        for name, spec, grid in cases:
            polished = statistics.median(times[(name, "polished")]) * 1e3
            alone = statistics.median(times[(name, "grid")]) * 1e3
            row = f"| {name}.toml | {polished:.2f} | {alone:.2f} | {polished / alone:.2f}x |"
            if args.baseline:
                row += f" {statistics.median(times[(name, 'baseline')]) * 1e3:.2f} |"
            if args.instructions:
                p, g = instructions(args.bin, spec), instructions(args.bin, grid)
                if p and g:
                    row += f" {p / 1e6:.1f} | {g / 1e6:.1f} | {p / g:.2f}x |"
                else:
                    row += " - | - | - |"
            print(row)
    print(
        f"\n{args.runs} rounds, load average {min(loads):.2f} to {max(loads):.2f}, "
        f"{os.cpu_count()} CPUs"
    )


if __name__ == "__main__":
    main()
