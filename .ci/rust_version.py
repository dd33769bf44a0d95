#!/usr/bin/env python3
"""Fails unless every workspace member's `rust-version` is at least the newest
`rust-version` any of its locked (normal) dependencies declares; builds the
workspace with that toolchain when rustup has it installed."""
import json
import subprocess
import sys


def key(version):
    parts = [int(x) for x in version.split(".")]
    return tuple(parts + [0] * (3 - len(parts)))


meta = json.loads(
    subprocess.check_output(["cargo", "metadata", "--format-version", "1", "--locked"])
)
packages = {p["id"]: p for p in meta["packages"]}
nodes = {n["id"]: n for n in meta["resolve"]["nodes"]}


def dependencies(root):
    seen, stack = set(), [root]
    while stack:
        node = stack.pop()
        if node in seen:
            continue
        seen.add(node)
        for dep in nodes[node]["deps"]:
            if any(k["kind"] is None for k in dep["dep_kinds"]):
                stack.append(dep["pkg"])
    seen.discard(root)
    return seen


failed = False
declared = set()
for member in meta["workspace_members"]:
    package = packages[member]
    own = package.get("rust_version")
    newest = max(
        (packages[d] for d in dependencies(member) if packages[d].get("rust_version")),
        key=lambda p: key(p["rust_version"]),
    )
    need = newest["rust_version"]
    print(f"{package['name']}: rust-version {own}, dependencies need {need} ({newest['name']} {newest['version']})")
    if own is None or key(own) < key(need):
        print(f"  error: raise rust-version of {package['name']} to {need}", file=sys.stderr)
        failed = True
    if own:
        declared.add(own)
if failed:
    sys.exit(1)
toolchains = subprocess.run(["rustup", "toolchain", "list"], capture_output=True, text=True).stdout
for version in sorted(declared):
    if any(line.startswith(version + "-") or line.startswith(version + ".0-") for line in toolchains.splitlines()):
        subprocess.check_call(["cargo", f"+{version}", "check", "--workspace", "--all-targets", "--locked"])
    else:
        print(f"(toolchain {version} not installed: not building with it)")
