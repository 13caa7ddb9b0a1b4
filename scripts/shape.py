#!/usr/bin/env python3
"""The shape of the code, measured: the longest source files, the longest non-test functions,
every import circle between the modules of a crate, the crate roots that are not facades and
the modules that import from their crate root.

    python3 scripts/shape.py               # report
    python3 scripts/shape.py --check       # exit 1 when a limit is broken
    python3 scripts/shape.py --rev HEAD~3  # the same, of a commit (read through `git show`)

Limits (the project's style): no source file over 1,200 lines outside `vendor/`, no non-test
function over 120 lines, no module that imports (`crate::`/`super::` paths, `use` or inline) a
module that imports it back, directly or through others. A crate's `lib.rs` is a facade: module
declarations, `use` and `pub use` re-exports and the crate doc; it defines no item (struct,
enum, union, trait, fn, impl, const, static, type, macro, inline module) beyond the consts of
`ROOT_ALLOWED`. No module names an item defined in its crate root file (`lib.rs`, or `main.rs`
without one) through `crate::` or `super::` paths (a back-arrow: the root declares the module,
so the module must not lean on the root); an item the root re-exports is named through the
module that defines it. A module is a file (`foo.rs` or `foo/mod.rs`); test code
(`#[cfg(test)]` modules, `tests/`, `*_tests.rs`, `tests.rs`) counts for file length only. A rough
lexer (strings, chars, comments, raw strings) is enough for this code base.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MAX_FILE_LINES = 1200
MAX_FN_LINES = 120
SKIP_DIRS = {"target", "vendor", ".git", "node_modules"}
# The items a crate root may define beside its facade (a version-like const).
ROOT_ALLOWED = {"VERSION"}


class Tree:
    """The source files of the working tree, or of commit `rev` (through `git`)."""

    def __init__(self, rev: str | None = None):
        self.rev = rev
        self._cache: dict[Path, str] = {}
        if rev is None:
            paths = [p.relative_to(ROOT) for p in ROOT.rglob("*.rs")]
        else:
            names = subprocess.run(
                ["git", "-C", str(ROOT), "ls-tree", "-r", "--name-only", rev],
                check=True, capture_output=True, text=True,
            ).stdout.split("\n")
            paths = [Path(n) for n in names if n.endswith(".rs")]
        self.paths = sorted(
            rel for rel in paths if not any(part in SKIP_DIRS or part.startswith(".") for part in rel.parts)
        )
        self._all = set(self.paths)

    def exists(self, rel: Path) -> bool:
        return rel in self._all

    def read(self, rel: Path) -> str:
        if rel not in self._cache:
            if self.rev is None:
                self._cache[rel] = (ROOT / rel).read_text()
            else:
                self._cache[rel] = subprocess.run(
                    ["git", "-C", str(ROOT), "show", f"{self.rev}:{rel.as_posix()}"],
                    check=True, capture_output=True, text=True,
                ).stdout
        return self._cache[rel]


TREE = Tree()


def source_files() -> list[Path]:
    """The source files, relative to the repository root."""
    return TREE.paths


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


def functions(rel: Path) -> list[tuple[int, str, int]]:
    """(lines, name, first line) of every non-test function of `rel`."""
    if is_test_file(rel):
        return []
    code = strip_code(TREE.read(rel))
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


def non_test_code(rel: Path) -> str:
    """The code of `rel`, comments, strings and `#[cfg(test)]` modules blanked."""
    code = strip_code(TREE.read(rel))
    for a, b in test_ranges(code):
        code = code[:a] + re.sub(r"[^\n]", " ", code[a : b + 1]) + code[b + 1 :]
    return code


def use_tree(code: str, i: int) -> tuple[list[list[str]], int]:
    """The paths of the use tree (or path) that starts at `code[i]`, groups expanded at every
    level (`a::{b, c::{d, e}}`), `as` renames dropped; and where it ends."""
    n = len(code)

    def ws(j: int) -> int:
        while j < n and code[j].isspace():
            j += 1
        return j

    def tree(j: int) -> tuple[list[list[str]], int]:
        segs: list[str] = []
        j = ws(j)
        while j < n:
            if code[j] == "{":
                out: list[list[str]] = []
                j += 1
                while True:
                    j = ws(j)
                    if j < n and code[j] == "}":
                        return [segs + p for p in out] or [segs], j + 1
                    sub_paths, j = tree(j)
                    out += sub_paths
                    j = ws(j)
                    if j < n and code[j] == ",":
                        j += 1
                    elif j < n and code[j] == "}":
                        continue
                    else:
                        return [segs + p for p in out] or [segs], j
            m = re.match(r"\*|\w+", code[j:])
            if not m:
                break
            segs.append(m.group(0))
            j = ws(j + len(m.group(0)))
            m = re.match(r"as\s+\w+", code[j:])
            if m:
                j = ws(j + len(m.group(0)))
            if code.startswith("::", j):
                j = ws(j + 2)
            else:
                break
        return [segs], j

    return tree(i)


def crate_paths(code: str) -> list[tuple[str, list[str]]]:
    """Every `crate::...` / `super::...` path of `code` (use trees expanded): (head, segments
    after the head)."""
    out = []
    for m in re.finditer(r"(?<![\w:])(crate|super)\s*::", code):
        paths, _ = use_tree(code, m.end())
        out += [(m.group(1), segs) for segs in paths]
    return out


def crate_modules() -> dict[str, tuple[Path, dict[tuple[str, ...], Path]]]:
    """Per crate: its root file and its modules (module path -> file), test files left out.
    The root is `lib.rs`, or `main.rs` when there is no `lib.rs` (a `main.rs` beside a
    `lib.rs` is a crate of its own, as are the files of `bin/`)."""
    files: dict[str, dict[tuple[str, ...], Path]] = {}
    roots: dict[str, Path] = {}
    for rel in source_files():
        c = crate_of(rel)
        if c is None or is_test_file(rel):
            continue
        mod = module_path(rel, c[1])
        if mod[:1] == ("bin",):
            continue
        if rel == c[1] / "main.rs" and TREE.exists(c[1] / "lib.rs"):
            continue
        if mod == ():
            roots[str(c[0])] = rel
        files.setdefault(str(c[0]), {})[mod] = rel
    return {crate: (roots[crate], mods) for crate, mods in files.items() if crate in roots}


def resolve(mod: tuple[str, ...], rel: Path, head: str, segs: list[str], mods) -> tuple[tuple[str, ...], list[str]]:
    """The module a path of module `mod` (file `rel`) reaches through its modules, and the
    segments after it."""
    if head == "crate":
        base: tuple[str, ...] = ()
    else:
        base = mod[:-1]
        while segs and segs[0] == "super":
            segs, base = segs[1:], base[:-1]
    target = base
    for k, s in enumerate(segs):
        if target + (s,) in mods:
            target = target + (s,)
        else:
            return target, segs[k:]
    return target, []


def import_edges() -> dict[str, dict[tuple[str, ...], set[tuple[str, ...]]]]:
    """Per crate: module -> modules it names through `crate::` or `super::` paths."""
    crates: dict[str, dict[tuple[str, ...], set[tuple[str, ...]]]] = {}
    for crate, (_, mods) in crate_modules().items():
        edges: dict[tuple[str, ...], set[tuple[str, ...]]] = {m: set() for m in mods}
        for mod, rel in mods.items():
            for head, segs in crate_paths(non_test_code(rel)):
                target, _ = resolve(mod, rel, head, segs, mods)
                if target != mod and target in mods:
                    # a module naming its own ancestor (lib.rs, a parent's items) is a use
                    # of the parent; naming a child is a use of the child
                    edges[mod].add(target)
        crates[crate] = edges
    return crates


def top_level_items(code: str) -> list[tuple[str, str, int]]:
    """(kind, name, line) of every item at the top level of `code` (stripped, test modules
    blanked): `use`, `mod` (a declaration `mod x;`) and `mod-inline`, `extern-crate`, and the
    definitions (`struct`, `enum`, `fn`, `impl`, `const`, ...; `impl` has no name)."""
    out = []
    i, n = 0, len(code)
    while i < n:
        while i < n and (code[i].isspace() or code[i] == ";"):
            i += 1
        if i >= n:
            break
        if code.startswith("#", i):
            j = code.find("[", i)
            i = block_end_of(code, j, "[", "]") + 1
            continue
        start = i
        # the header: up to `;` or a block at depth 0 (brackets and parentheses nested)
        depth = 0
        while i < n:
            c = code[i]
            if c in "([":
                depth += 1
            elif c in ")]":
                depth -= 1
            elif depth <= 0 and c in ";{":
                break
            i += 1
        header = code[start:i]
        if i < n and code[i] == "{":
            i = block_end(code, i) + 1
        else:
            i += 1
        line = code.count("\n", 0, start) + 1
        h = re.sub(r"^pub(\s*\([^)]*\))?\s+", "", header.strip())
        m = re.match(r"(?:(?:unsafe|async|const|extern(?:\s+\w+)?)\s+)*fn\s+(\w+)", h)
        if m:
            out.append(("fn", m.group(1), line))
            continue
        m = re.match(r"(?:unsafe\s+)?impl\b", h)
        if m:
            out.append(("impl", "", line))
            continue
        m = re.match(r"(use|mod|struct|enum|union|trait|const|static|type|macro_rules!)\s*(?:mut\s+)?(\w+)?", h)
        if m:
            kind, name = m.group(1), m.group(2) or ""
            if kind == "mod" and code[i - 1] == "}":
                kind = "mod-inline"
            if kind == "macro_rules!":
                kind = "macro"
            out.append((kind, name, line))
            continue
        m = re.match(r"(?:unsafe\s+)?(trait)\s+(\w+)", h)
        if m:
            out.append(("trait", m.group(2), line))
            continue
        if re.match(r"extern\s+crate\b", h):
            out.append(("extern-crate", "", line))
            continue
        if h.startswith("macro_rules"):
            out.append(("macro", "", line))
            continue
        out.append(("item", h.split()[0] if h.split() else "", line))
    return out


def block_end_of(code: str, open_at: int, o: str, c: str) -> int:
    depth = 0
    for j in range(open_at, len(code)):
        if code[j] == o:
            depth += 1
        elif code[j] == c:
            depth -= 1
            if depth == 0:
                return j
    return len(code) - 1


FACADE_KINDS = {"use", "mod", "extern-crate"}


def root_definitions(rel: Path) -> list[tuple[str, str, int]]:
    """The items crate root `rel` defines (what is not a module declaration or a `use`), the
    allowed consts left out."""
    return [
        (kind, name, line)
        for kind, name, line in top_level_items(non_test_code(rel))
        if kind not in FACADE_KINDS and not (kind == "const" and name in ROOT_ALLOWED)
    ]


def facade_breaks() -> list[str]:
    """Every item a `lib.rs` defines instead of being a facade."""
    out = []
    for crate, (root, _) in sorted(crate_modules().items()):
        if root.name != "lib.rs":
            continue
        for kind, name, line in root_definitions(root):
            out.append(f"{root}:{line}: {kind} {name}".rstrip())
    return out


def back_arrows() -> list[str]:
    """Every `crate::X` / `super::X` path of a module (not the root) to an item X defined in
    the crate root file itself (a glob `crate::*` when the root defines any)."""
    out = []
    for crate, (root, mods) in sorted(crate_modules().items()):
        defined = {name for kind, name, _ in top_level_items(non_test_code(root)) if kind not in FACADE_KINDS and name}
        if not defined:
            continue
        for mod, rel in sorted(mods.items()):
            if mod == ():
                continue
            code = non_test_code(rel)
            seen = set()
            for head, segs in crate_paths(code):
                target, rest = resolve(mod, rel, head, segs, mods)
                if target != () or not rest:
                    continue
                name = rest[0]
                if name in defined or name == "*":
                    what = f"{head}::{'::'.join(segs)}"
                    if what not in seen:
                        seen.add(what)
                        out.append(f"{rel}: {what} (defined in {root})")
    return out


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
    ap.add_argument("--rev", help="measure the files of this commit (git) instead of the working tree")
    a = ap.parse_args()
    global TREE
    if a.rev:
        TREE = Tree(a.rev)
    broken = []

    sizes = sorted(((len(TREE.read(rel).splitlines()), rel) for rel in source_files()), reverse=True)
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

    print("crate roots that are not facades (items a lib.rs defines):")
    facades = facade_breaks()
    for f in facades:
        print(f"  {f}")
    if not facades:
        print("  none")
    broken += [f"not a facade: {f}" for f in facades]

    print("back-arrows (a module naming an item its crate root defines):")
    arrows = back_arrows()
    for f in arrows:
        print(f"  {f}")
    if not arrows:
        print("  none")
    broken += [f"back-arrow: {f}" for f in arrows]

    if a.check and broken:
        print("limits broken:", *broken, sep="\n  ")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
