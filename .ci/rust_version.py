#!/usr/bin/env python3
"""Fails unless every workspace member's `rust-version` is at least the newest
`rust-version` any of its locked (normal) dependencies declares, each member
resolved on its own as `cargo tree -p` does (so the library is not charged for
the command line's dependencies); builds with that toolchain when rustup has
it installed."""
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
by_name = {(p["name"], p["version"]): p for p in meta["packages"]}


def dependencies(package):
    """The packages `package` needs to build, with its own features only."""
    tree = subprocess.check_output(
        ["cargo", "tree", "--locked", "-p", package["name"], "-e", "normal",
         "--prefix", "none", "--format", "{p}"],
        text=True,
    )
    found = []
    for line in tree.splitlines():
        fields = line.split(" ")
        if len(fields) < 2:
            continue
        name, version = fields[0], fields[1].lstrip("v")
        dep = by_name.get((name, version))
        if dep and dep["name"] != package["name"]:
            found.append(dep)
    return found


failed = False
declared = set()
for member in meta["workspace_members"]:
    package = packages[member]
    own = package.get("rust_version")
    newest = max(
        (d for d in dependencies(package) if d.get("rust_version")),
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
