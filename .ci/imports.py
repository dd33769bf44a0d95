#!/usr/bin/env python3
"""The library's import graph: every `crate::`, `super::`, `self::` and
child-module path outside test code, in `use` lines and inline alike.

    python3 .ci/imports.py            # fail on any cycle; check docs/architecture.md
    python3 .ci/imports.py --write    # also rewrite the generated table column
    python3 .ci/imports.py --graph    # print every file's imports

A path is charged to the file that defines the item it names: the deepest
source file its module segments reach, then through that file's `pub use`
re-exports (`crate::Error` is `src/error.rs`, not `src/lib.rs`). A `mod x;`
declaration is no import. Test code (`#[cfg(test)]` items) and comments are
left out. It fails when two source files import each other through any chain,
or when two top-level modules do, and when the "imports" column of the module
table in docs/architecture.md differs from what the code imports.
"""

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "src"
DOC = ROOT / "docs" / "architecture.md"


def strip_comments_and_strings(text):
    """The code with comments, strings and char literals blanked (newlines kept)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            i = j
        elif text.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if text.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif text.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            out.append("\n" * text.count("\n", i, j))
            i = j
        elif c == "r" and re.match(r'r#*"', text[i:]) and not re.match(r"\w", text[i - 1 : i] or " "):
            m = re.match(r'r(#*)"', text[i:])
            end = '"' + m.group(1)
            j = text.find(end, i + len(m.group(0)))
            j = n if j < 0 else j + len(end)
            out.append('""' + "\n" * text.count("\n", i, j))
            i = j
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append('""' + "\n" * text.count("\n", i, j))
            i = j + 1
        elif c == "'":
            # A char literal ('a', '\n', '\u{1b}'), not a lifetime ('a).
            m = re.match(r"'(\\u\{[0-9a-fA-F]+\}|\\.|[^\\'])'", text[i:])
            if m:
                out.append("' '")
                i += len(m.group(0))
            else:
                out.append(c)
                i += 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def strip_test_items(code):
    """The code without the items under `#[cfg(test)]`."""
    while True:
        m = re.search(r"#\[cfg\(test\)\]", code)
        if not m:
            return code
        i = m.end()
        depth = 0
        while i < len(code):
            if code[i] == ";" and depth == 0:
                i += 1
                break
            if code[i] == "{":
                depth += 1
            elif code[i] == "}":
                depth -= 1
                if depth == 0:
                    i += 1
                    break
            i += 1
        code = code[: m.start()] + "\n" * code.count("\n", m.start(), i) + code[i:]


def module_path(path):
    """`src/tune/input/types.rs` -> ['tune', 'input', 'types']."""
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] in ("mod", "lib"):
        parts.pop()
    return parts


def file_of(parts):
    """The source file of module `parts`, or None."""
    if not parts:
        return SRC / "lib.rs"
    base = SRC.joinpath(*parts)
    for f in (base.with_suffix(".rs"), base / "mod.rs"):
        if f.is_file():
            return f
    return None


def split_top(s):
    """`a, b::{c, d}, e` -> ['a', 'b::{c, d}', 'e']."""
    items, depth, cur = [], 0, ""
    for ch in s:
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
        if ch == "," and depth == 0:
            items.append(cur)
            cur = ""
        else:
            cur += ch
    items.append(cur)
    return [x.strip() for x in items if x.strip()]


def expand(tree, prefix=()):
    """A use tree -> [(segments, the name it binds)]."""
    tree = re.sub(r"\s*::\s*", "::", tree.strip()).lstrip(":")
    m = re.match(r"^(.*?)::\{(.*)\}$", tree, re.S) or re.match(r"^()\{(.*)\}$", tree, re.S)
    if m:
        head = tuple(s for s in m.group(1).split("::") if s)
        out = []
        for sub in split_top(m.group(2)):
            out += expand(sub, prefix + head)
        return out
    alias = None
    am = re.match(r"^(.*?)\s+as\s+(\w+)$", tree)
    if am:
        tree, alias = am.group(1), am.group(2)
    segs = prefix + tuple(p for p in tree.split("::") if p)
    if segs and segs[-1] == "self":
        segs = segs[:-1]
    if segs and segs[-1] == "*":
        return [(segs[:-1], None)]
    name = alias or (segs[-1] if segs else None)
    return [(segs, name)]


class File:
    def __init__(self, path):
        self.path = path
        self.module = module_path(path)
        text = path.read_text()
        self.code = strip_test_items(strip_comments_and_strings(text))
        self.children = set(re.findall(r"\bmod\s+(\w+)\s*;", self.code))
        self.uses = []  # (segments, bound name, is_pub)
        for m in re.finditer(r"(\bpub(?:\([^)]*\))?\s+)?\buse\s+([^;]+);", self.code):
            tree = m.group(2)
            for segs, name in expand(tree):
                self.uses.append((segs, name, bool(m.group(1))))
        # Inline paths: crate::..., super::..., self::..., child::...
        self.inline = []
        body = self.body = re.sub(r"\b(use\s+[^;]+|mod\s+\w+\s*);", "", self.code)
        heads = ["crate", "super", "self"] + sorted(self.children)
        for m in re.finditer(r"(?<![\w:])((?:%s)(?:::\w+)+)" % "|".join(heads), body):
            self.inline.append(tuple(m.group(1).split("::")))

    def names(self, name):
        """Whether the file's code (its `use` lines aside) names `name`."""
        return bool(name) and re.search(r"\b%s\b" % re.escape(name), self.body) is not None

    def absolute(self, segs):
        """Segments relative to this file -> segments from the crate root, or None (extern)."""
        if not segs:
            return None
        here = list(self.module)
        if segs[0] == "crate":
            return list(segs[1:])
        if segs[0] in ("super", "self"):
            base = here
            rest = list(segs)
            while rest and rest[0] in ("super", "self"):
                if rest.pop(0) == "super":
                    base = base[:-1]
            return base + rest
        if segs[0] in self.children:
            return here + list(segs)
        return None


def main():
    files = {p: File(p) for p in sorted(SRC.rglob("*.rs"))}
    # `pub use` re-exports per file: bound name -> absolute segments.
    reexports = {}
    for f in files.values():
        reexports[f.path] = {
            name: f.absolute(segs)
            for segs, name, is_pub in f.uses
            if is_pub and name and f.absolute(segs) is not None
        }

    def resolve(parts, seen=()):
        """Absolute segments -> the file defining what they name."""
        k = 0
        while k < len(parts) and file_of(parts[: k + 1]) is not None:
            k += 1
        f = file_of(parts[:k])
        if k < len(parts) and f in reexports and (f, parts[k]) not in seen:
            target = reexports[f].get(parts[k])
            if target is not None:
                return resolve(target + list(parts[k + 1 :]), seen + ((f, parts[k]),))
        return f

    edges = {p: set() for p in files}
    for f in files.values():
        # A re-export is the file's interface, not a use of it (the path is
        # charged to the files that import through it), unless the file's
        # own code names what it re-exports.
        used = [segs for segs, name, is_pub in f.uses if not is_pub or f.names(name)]
        for segs in used + f.inline:
            a = f.absolute(segs)
            if a is None:
                continue
            target = resolve(a)
            if target is not None and target != f.path:
                edges[f.path].add(target)

    rel = lambda p: str(p.relative_to(ROOT))
    failures = []
    for scc in sccs(edges):
        if len(scc) > 1:
            failures.append("import cycle between files: " + ", ".join(sorted(rel(p) for p in scc)))
    top = lambda p: (module_path(p) or ["lib"])[0]
    modules = {}
    for p, ts in edges.items():
        modules.setdefault(top(p), set()).update(top(t) for t in ts if top(t) != top(p))
    # `error` composes every stage's error type; the stages beneath it form
    # no cycle among themselves.
    stages = {m: {t for t in ts if t != "error"} for m, ts in modules.items() if m != "error"}
    for scc in sccs(stages):
        if len(scc) > 1:
            failures.append("import cycle between modules: " + ", ".join(sorted(scc)))

    if "--graph" in sys.argv:
        for p in sorted(edges):
            print(rel(p), "->", ", ".join(sorted(rel(t) for t in edges[p])) or "-")
    failures += check_doc(modules, "--write" in sys.argv)
    for f in failures:
        print(f, file=sys.stderr)
    groups = lambda g: sorted((len(s) for s in sccs(g) if len(s) > 1), reverse=True)
    print(
        f"imports: {len(files)} files, {sum(map(len, edges.values()))} imports; "
        f"files in import cycles: {groups(edges) or 'none'}; "
        f"modules in import cycles (error aside): {groups(stages) or 'none'}"
    )
    return 1 if failures else 0


def sccs(graph):
    """Tarjan's strongly connected components of {node: set(nodes)}."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            out.append(comp)

    sys.setrecursionlimit(10000)
    for v in list(graph):
        if v not in index:
            visit(v)
    return out


# The first layer of entry points: only from here up may code return `inshape::Error`.
ENTRY_LAYER = 6
HEADER = "| layer | module | owns | imports (checked by `.ci/imports.py`) |"


def check_doc(modules, write):
    """The module table of docs/architecture.md against the imports: one row
    per top-level module, its last column exactly the modules it imports,
    none from a higher layer (`error`, which composes every stage's error,
    stands beside the layers), and none below the entry points importing
    `error`."""
    lines = DOC.read_text().split("\n")
    if HEADER not in lines:
        return [f"docs/architecture.md: no module table (a line `{HEADER}`)"]
    start = lines.index(HEADER) + 2
    end = start
    while end < len(lines) and lines[end].startswith("|"):
        end += 1
    failures, layers, seen, layer = [], {}, {}, None
    rows = []
    for k in range(start, end):
        cells = lines[k].split(" | ")
        m = re.match(r"^\|\s*(\d+)?", cells[0])
        if m and m.group(1):
            layer = int(m.group(1))
        name = re.match(r"\s*`([a-z_]+)(?:/|\.rs)`", cells[1])
        if not name:
            failures.append(f"docs/architecture.md:{k + 1}: no `module/` or `module.rs` in the row")
            continue
        name = name.group(1)
        layers[name] = layer
        seen[name] = k
        rows.append((k, name, cells))
    for name in sorted(set(modules) - set(seen) - {"lib"}):
        failures.append(f"docs/architecture.md: module `{name}` has no row in the module table")
    for name in sorted(set(seen) - set(modules)):
        failures.append(f"docs/architecture.md:{seen[name] + 1}: `{name}` is not a module")
    for k, name, cells in rows:
        imported = sorted(t for t in modules.get(name, ()) if t != "lib")
        cell = ", ".join(f"`{t}`" for t in imported) or "-"
        if cells[-1].rstrip(" |") != cell:
            if write:
                lines[k] = " | ".join(cells[:-1] + [cell]) + " |"
            else:
                failures.append(
                    f"docs/architecture.md:{k + 1}: `{name}` imports {cell}, the table says "
                    f"{cells[-1].rstrip(' |')} (python3 .ci/imports.py --write)"
                )
        if "error" in imported and layers[name] is not None and layers[name] < ENTRY_LAYER:
            failures.append(
                f"`{name}` (layer {layers[name]}) imports `error`: below the entry points a "
                "stage returns its own error enum"
            )
        if name != "error":
            for t in imported:
                if t in layers and layers[t] is not None and layers[name] is not None and layers[t] > layers[name]:
                    failures.append(
                        f"`{name}` (layer {layers[name]}) imports `{t}` from layer {layers[t]} above it"
                    )
    if write:
        DOC.write_text("\n".join(lines))
    return failures


if __name__ == "__main__":
    sys.exit(main())
