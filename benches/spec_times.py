#!/usr/bin/env python3
"""Whole-process design time of every shipped spec (docs/performance.md).

Runs `inshape design SPEC --format json` for every `specs/*.toml`, the specs
interleaved round by round (so that a change of the machine's load touches
every spec alike), and prints a Markdown table of the median, minimum and
the load average, plus the median over all specs. With `--baseline BIN`
a second binary is timed in the same rounds (a before/after column); with
`--instructions` each spec's instruction count (valgrind's callgrind, all
threads; independent of the load) is added.

    python3 benches/spec_times.py [--bin target/release/inshape]
        [--runs 20] [--baseline OTHER_BIN] [--instructions] [--json OUT]

Nothing here is asserted: the goals (every spec at most 16 ms, the median at
most 5 ms at load below 1.5) are read off the table.
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def load():
    return os.getloadavg()[0]


def run_once(binary, spec):
    start = time.perf_counter()
    done = subprocess.run(
        [binary, "design", str(spec), "--format", "json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        check=False,
    )
    elapsed = time.perf_counter() - start
    if done.returncode not in (0, 1):
        sys.exit(f"{binary} design {spec} exited {done.returncode}")
    return elapsed, done.stdout


def instructions(binary, spec):
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        subprocess.run(
            [
                "valgrind",
                "--tool=callgrind",
                f"--callgrind-out-file={out}",
                binary,
                "design",
                str(spec),
                "--format",
                "json",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            check=False,
        )
        text = out.read_text()
    m = re.search(r"^summary:\s+(\d+)", text, re.M) or re.search(r"^totals:\s+(\d+)", text, re.M)
    return int(m.group(1)) if m else None


def summary(design_json):
    try:
        d = json.loads(design_json)
    except ValueError:
        return "", None
    cert = d.get("certificate", {})
    return d.get("method", ""), cert.get("passed")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bin", default=str(ROOT / "target/release/inshape"))
    parser.add_argument("--baseline", help="another inshape binary timed in the same rounds")
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--instructions", action="store_true")
    parser.add_argument("--json", help="write the raw figures here")
    parser.add_argument("specs", nargs="*", help="default: specs/*.toml")
    args = parser.parse_args()
    specs = [Path(s) for s in args.specs] or sorted((ROOT / "specs").glob("*.toml"))
    binaries = [args.bin] + ([args.baseline] if args.baseline else [])
    times = {(b, s): [] for b in binaries for s in specs}
    outputs = {}
    loads = [load()]
    for b in binaries:
        for s in specs:
            _, out = run_once(b, s)  # warm the page cache
            outputs[(b, s)] = out
    for _ in range(args.runs):
        for s in specs:
            for b in binaries:
                t, _ = run_once(b, s)
                times[(b, s)].append(t)
        loads.append(load())
    counts = {}
    if args.instructions:
        for b in binaries:
            for s in specs:
                counts[(b, s)] = instructions(b, s)
    print(f"uptime load average over the runs: {min(loads):.2f} to {max(loads):.2f}")
    head = "| spec | method | median ms | min ms |"
    rule = "|---|---|---|---|"
    if args.baseline:
        head += " baseline median ms | baseline min ms |"
        rule += "---|---|"
    if args.instructions:
        head += " instructions (M) |" + (" baseline (M) |" if args.baseline else "")
        rule += "---|" + ("---|" if args.baseline else "")
    print(head)
    print(rule)
    medians = {b: [] for b in binaries}
    for s in specs:
        method, passed = summary(outputs[(args.bin, s)])
        cells = [s.name, method + ("" if passed else " (not certified)")]
        for b in binaries:
            ms = [1e3 * t for t in times[(b, s)]]
            medians[b].append(statistics.median(ms))
            cells += [f"{statistics.median(ms):.2f}", f"{min(ms):.2f}"]
        if args.instructions:
            for b in binaries:
                c = counts[(b, s)]
                cells.append("-" if c is None else f"{c / 1e6:.1f}")
        print("| " + " | ".join(cells) + " |")
    for b in binaries:
        m = medians[b]
        print(
            f"{b}: median over specs {statistics.median(m):.2f} ms, "
            f"largest {max(m):.2f} ms, {sum(x > 16.0 for x in m)} above 16 ms"
        )
    if args.json:
        raw = {
            "loads": loads,
            "times": {f"{b}|{s.name}": times[(b, s)] for b in binaries for s in specs},
            "instructions": {f"{b}|{s.name}": counts.get((b, s)) for b in binaries for s in specs},
        }
        Path(args.json).write_text(json.dumps(raw, indent=1))


if __name__ == "__main__":
    main()
