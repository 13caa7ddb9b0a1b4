#!/usr/bin/env python3
"""The shape of the code, measured: the longest source files, the longest non-test functions,
and every import circle between the modules of a crate.

    python3 scripts/shape.py            # report
    python3 scripts/shape.py --check    # exit 1 when a limit is broken

Limits (the project's style): no source file over 1,200 lines outside `vendor/`, no non-test
function over 120 lines, no module that imports (`crate::`/`super::` paths, `use` or inline) a
module that imports it back, directly or through others. A module is a file (`foo.rs` or
`foo/mod.rs`); test code (`#[cfg(test)]` modules, `tests/`, `*_tests.rs`) counts for file length
only. A rough lexer (strings, chars, comments, raw strings) is enough for this code base.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MAX_FILE_LINES = 1200
MAX_FN_LINES = 120
SKIP_DIRS = {"target", "vendor", ".git", "node_modules"}


def source_files() -> list[Path]:
    out = []
    for p in sorted(ROOT.rglob("*.rs")):
        rel = p.relative_to(ROOT)
        if any(part in SKIP_DIRS or part.startswith(".") for part in rel.parts):
            continue
        out.append(p)
    return out


def strip_code(text: str) -> str:
    """The text with comments, strings and char literals blanked (newlines kept)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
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
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c == "r" and re.match(r'r#*"', text[i:]) and (i == 0 or not text[i - 1].isalnum()):
            m = re.match(r'r(#*)"', text[i:])
            end = text.find('"' + m.group(1), i + len(m.group(0)))
            j = n if end < 0 else end + 1 + len(m.group(1))
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append(re.sub(r"[^\n]", " ", text[i : j + 1]))
            i = j + 1
        elif c == "'" and re.match(r"'(\\.|[^\\'])'|'\\u\{[0-9a-fA-F]+\}'|'\\x[0-9a-fA-F]{2}'", text[i:]):
            m = re.match(r"'(\\.|[^\\'])'|'\\u\{[0-9a-fA-F]+\}'|'\\x[0-9a-fA-F]{2}'", text[i:])
            out.append(" " * len(m.group(0)))
            i += len(m.group(0))
        else:
            out.append(c)
            i += 1
    return "".join(out)


def block_end(code: str, open_at: int) -> int:
    depth = 0
    for j in range(open_at, len(code)):
        if code[j] == "{":
            depth += 1
        elif code[j] == "}":
            depth -= 1
            if depth == 0:
                return j
    return len(code) - 1


def test_ranges(code: str) -> list[tuple[int, int]]:
    ranges = []
    for m in re.finditer(r"#\[cfg\(test\)\]\s*(pub(\([^)]*\))?\s+)?mod\s+\w+\s*\{", code):
        start = m.end() - 1
        ranges.append((m.start(), block_end(code, start)))
    return ranges


def is_test_file(rel: Path) -> bool:
    return rel.parts[0] == "tests" or rel.name.endswith("_tests.rs") or rel.name == "tests.rs"


def functions(path: Path) -> list[tuple[int, str, int]]:
    """(lines, name, first line) of every non-test function of `path`."""
    rel = path.relative_to(ROOT)
    if is_test_file(rel):
        return []
    code = strip_code(path.read_text())
    tests = test_ranges(code)
    out = []
    for m in re.finditer(r"\bfn\s+(\w+)[^;{]*?\{", code):
        if any(a <= m.start() <= b for a, b in tests):
            continue
        end = block_end(code, m.end() - 1)
        first = code.count("\n", 0, m.start()) + 1
        last = code.count("\n", 0, end) + 1
        out.append((last - first + 1, f"{rel}:{first} {m.group(1)}", first))
    return out


def crate_of(rel: Path) -> tuple[Path, Path] | None:
    """(crate root dir, src dir) of a file under some `*/src/`."""
    parts = rel.parts
    if "src" not in parts:
        return None
    i = parts.index("src")
    return Path(*parts[:i]) if i else Path("."), Path(*parts[: i + 1])


def module_path(rel: Path, src: Path) -> tuple[str, ...]:
    inner = rel.relative_to(src).with_suffix("")
    parts = list(inner.parts)
    if parts[-1] in ("mod", "lib", "main"):
        parts = parts[:-1]
    if parts and parts[0] == "bin":
        return ("bin",) + tuple(parts[1:])
    return tuple(parts)


def import_edges() -> dict[str, dict[tuple[str, ...], set[tuple[str, ...]]]]:
    """Per crate: module -> modules it names through `crate::` or `super::` paths."""
    crates: dict[str, dict[tuple[str, ...], set[tuple[str, ...]]]] = {}
    files: dict[str, dict[tuple[str, ...], Path]] = {}
    for p in source_files():
        rel = p.relative_to(ROOT)
        c = crate_of(rel)
        if c is None or is_test_file(rel):
            continue
        mod = module_path(rel, c[1])
        if mod[:1] == ("bin",):
            continue
        files.setdefault(str(c[0]), {})[mod] = p
    for crate, mods in files.items():
        edges: dict[tuple[str, ...], set[tuple[str, ...]]] = {m: set() for m in mods}
        for mod, p in mods.items():
            code = strip_code(p.read_text())
            for a, b in test_ranges(code):
                code = code[:a] + " " * (b - a + 1) + code[b + 1 :]
            # expand `use crate::{a, b::c}` groups one level
            paths = []
            for m in re.finditer(r"\b(crate|super)((?:::\w+)+|::\{[^}]*\})", code):
                head, tail = m.group(1), m.group(2)
                if tail.startswith("::{"):
                    for item in tail[3:-1].split(","):
                        item = item.strip()
                        if item:
                            paths.append((head, [s for s in item.split("::") if s]))
                else:
                    segs = [s for s in tail.split("::") if s]
                    if segs and segs[-1] == "" :
                        segs = segs[:-1]
                    paths.append((head, segs))
            is_dir_mod = p.name in ("mod.rs", "lib.rs", "main.rs")
            for head, segs in paths:
                if head == "crate":
                    base: tuple[str, ...] = ()
                else:
                    base = mod if is_dir_mod else mod[:-1]
                    base = base[:-1] if is_dir_mod else base
                    while segs and segs[0] == "super":
                        segs, base = segs[1:], base[:-1]
                target = base
                for s in segs:
                    if target + (s,) in mods:
                        target = target + (s,)
                    else:
                        break
                if target != mod and target in mods:
                    # a module naming its own ancestor (lib.rs, a parent's items) is a use
                    # of the parent; naming a child is a use of the child
                    edges[mod].add(target)
        crates[crate] = edges
    return crates


def cycles(edges: dict[tuple[str, ...], set[tuple[str, ...]]]) -> list[list[tuple[str, ...]]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, on, stack, out = {}, {}, set(), [], []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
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
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in edges:
        if v not in index:
            visit(v)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="exit 1 when a limit is broken")
    ap.add_argument("--top", type=int, default=10, help="how many files and functions to list")
    a = ap.parse_args()
    broken = []

    sizes = sorted(((len(p.read_text().splitlines()), p.relative_to(ROOT)) for p in source_files()), reverse=True)
    print(f"largest source files (limit {MAX_FILE_LINES}):")
    for n, rel in sizes[: a.top]:
        print(f"  {n:6} {rel}")
    broken += [f"{rel}: {n} lines" for n, rel in sizes if n > MAX_FILE_LINES]

    fns = sorted((f for p in source_files() for f in functions(p)), reverse=True)
    print(f"longest non-test functions (limit {MAX_FN_LINES}):")
    for n, name, _ in fns[: a.top]:
        print(f"  {n:6} {name}")
    broken += [f"{name}: {n} lines" for n, name, _ in fns if n > MAX_FN_LINES]

    print("import circles between modules:")
    found = False
    for crate, edges in sorted(import_edges().items()):
        for comp in cycles(edges):
            found = True
            names = ", ".join("::".join(m) or "(crate root)" for m in comp)
            print(f"  {crate}: {names}")
            broken.append(f"{crate}: circle {names}")
    if not found:
        print("  none")

    if a.check and broken:
        print("limits broken:", *broken, sep="\n  ")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
