#!/usr/bin/env python3
"""The library's public API, listed from rustdoc's output.

    python3 .ci/public_api.py            # rewrite api/public-api.txt
    python3 .ci/public_api.py --check    # fail if it differs from the checked-in listing

Runs `cargo doc --no-deps` (the command `.ci/run` runs before this check, so
there it is already built) and reads rustdoc's list of every public item of
the `inshape` crate (`target/doc/inshape/all.html`: structs, enums, traits,
functions, constants, ...; `#[doc(hidden)]` items such as `__bench` are not
in it; modules, methods, fields and variants are not items there). One line
per item, `kind path`, sorted, then every second path of an item (a public
re-export of an item public elsewhere; there should be none: one path per
item); the last line counts the items. It fails on a second path, when the
listing differs from api/public-api.txt (a change to the surface is a
reviewed diff: regenerate, read the diff, commit it) or when there are more
than 175 items.
"""

import difflib
import html
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LISTING = ROOT / "api" / "public-api.txt"
ALL = ROOT / "target" / "doc" / "inshape" / "all.html"
LIMIT = 175
KINDS = {
    "structs": "struct",
    "enums": "enum",
    "unions": "union",
    "traits": "trait",
    "functions": "fn",
    "constants": "const",
    "statics": "static",
    "type-aliases": "type",
    "types": "type",
    "macros": "macro",
}


def items():
    """(kind, path) of every item rustdoc lists for the crate."""
    subprocess.run(["cargo", "doc", "--no-deps", "--quiet"], cwd=ROOT, check=True)
    text = ALL.read_text()
    out = []
    # <h3 id="structs">Structs</h3><ul class="all-items"><li><a href="...">path</a></li>...
    for section in re.finditer(r'<h3 id="([a-z-]+)">[^<]*</h3>\s*<ul[^>]*>(.*?)</ul>', text, re.S):
        kind = KINDS.get(section.group(1), section.group(1))
        for name in re.findall(r"<a href=\"[^\"]+\">([^<]+)</a>", section.group(2)):
            out.append((kind, "inshape::" + html.unescape(name)))
    return sorted(out, key=lambda kp: (kp[1], kp[0]))


def reexports():
    """`module: pub use path` for every re-export rustdoc shows as such: an
    item that is public at another path too (a re-export of an item from a
    private module is documented in place and is not one)."""
    out = []
    for page in sorted(ALL.parent.rglob("index.html")):
        text = page.read_text()
        section = re.search(r'id="reexports"(.*?)(?:<h2|$)', text, re.S)
        if not section:
            continue
        module = "::".join(["inshape", *page.parent.relative_to(ALL.parent).parts])
        for code in re.findall(r"<code>(.*?)</code>", section.group(1), re.S):
            line = html.unescape(re.sub(r"<[^>]+>", "", code)).strip()
            if line.startswith("pub use"):
                out.append(f"{module}: {line}")
    return out


def main():
    listed = items()
    again = reexports()
    text = "".join(f"{kind} {path}\n" for kind, path in listed)
    text += "".join(f"reexport {line}\n" for line in again)
    text += f"# {len(listed)} public items (rustdoc's all.html), at most {LIMIT}\n"
    status = 0
    if "--check" in sys.argv:
        old = LISTING.read_text() if LISTING.exists() else ""
        if old != text:
            sys.stdout.writelines(
                difflib.unified_diff(
                    old.splitlines(True), text.splitlines(True), "api/public-api.txt", "rustdoc"
                )
            )
            print(
                "the public API differs from api/public-api.txt: review the diff above, "
                "then run `python3 .ci/public_api.py` and commit the listing",
                file=sys.stderr,
            )
            status = 1
    else:
        LISTING.parent.mkdir(exist_ok=True)
        LISTING.write_text(text)
    print(f"public API: {len(listed)} items, {len(again)} second paths")
    if again:
        print("items public at more than one path (one path per item):", *again, sep="\n  ", file=sys.stderr)
        status = 1
    if len(listed) > LIMIT:
        print(f"more than {LIMIT} public items", file=sys.stderr)
        status = 1
    return status


if __name__ == "__main__":
    sys.exit(main())
