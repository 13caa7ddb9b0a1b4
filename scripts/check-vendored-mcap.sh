#!/usr/bin/env bash
# Checks that vendor/mcap differs from the registry's mcap 0.26.0 only by the changes PATCH.md
# describes: src/ identical but for the patched files below, whose differences are exactly
# vendor/mcap/<file name>.patch, the same README, and the same dependencies and features in
# Cargo.toml. Fetches the registry's copy into cargo's cache (one small crate) if needed.
# Exit 0 when the vendored copy is as described, 1 (with the differences) when it drifted.
set -euo pipefail
cd "$(dirname "$0")/.."
vendor=vendor/mcap
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/src"
cat >"$work/Cargo.toml" <<'TOML'
[package]
name = "fetch-mcap"
version = "0.0.0"
edition = "2021"
[dependencies]
mcap = { version = "=0.26.0", default-features = false }
TOML
: >"$work/src/lib.rs"
cargo fetch --quiet --manifest-path "$work/Cargo.toml"
registry=$(ls -d "${CARGO_HOME:-$HOME/.cargo}"/registry/src/*/mcap-0.26.0 | head -n 1)
# the patched files of PATCH.md, each with its diff vendor/mcap/<file name>.patch
patched=(src/write.rs src/records.rs src/sans_io/linear_reader.rs)
status=0
excludes=()
for f in "${patched[@]}"; do excludes+=("--exclude=$(basename "$f")"); done
if ! diff -r "${excludes[@]}" "$registry/src" "$vendor/src"; then
    echo "vendor/mcap/src differs from mcap 0.26.0 beyond ${patched[*]}" >&2
    status=1
fi
# an excluded name must not hide an unpatched file of the same name elsewhere
for f in $(cd "$registry" && find src -type f); do
    case " ${patched[*]} " in *" $f "*) continue ;; esac
    if ! cmp -s "$registry/$f" "$vendor/$f"; then
        echo "vendor/mcap/$f differs from mcap 0.26.0's" >&2
        status=1
    fi
done
if ! diff -q "$registry/README.md" "$vendor/README.md" >/dev/null; then
    echo "vendor/mcap/README.md differs from mcap 0.26.0's" >&2
    status=1
fi
for f in "${patched[@]}"; do
    name=$(basename "$f")
    diff -u --label "a/$f" --label "b/$f" "$registry/$f" "$vendor/$f" >"$work/$name.patch" || true
    if ! diff -u "$vendor/$name.patch" "$work/$name.patch"; then
        echo "$f differs from mcap 0.26.0 by more or less than vendor/mcap/$name.patch" >&2
        status=1
    fi
done
python3 - "$registry/Cargo.toml" "$vendor/Cargo.toml" <<'PY' || status=1
import sys, tomllib
def deps(path):
    t = tomllib.load(open(path, "rb"))
    out = {}
    tables = [t.get("dependencies", {})]
    for target in t.get("target", {}).values():
        tables.append(target.get("dependencies", {}))
    for table in tables:
        for name, spec in table.items():
            spec = {"version": spec} if isinstance(spec, str) else dict(spec)
            out[name] = (spec.get("version"), spec.get("optional", False),
                         tuple(sorted(spec.get("features", []))),
                         spec.get("default-features", True))
    p = t["package"]
    return out, t.get("features", {}), (p["name"], p["version"], p.get("edition"))
a, b = deps(sys.argv[1]), deps(sys.argv[2])
names = ("dependencies", "features", "package")
bad = [n for n, x, y in zip(names, a, b) if x != y]
if bad:
    for n, x, y in zip(names, a, b):
        if x != y:
            print(f"Cargo.toml {n}: registry {x} != vendored {y}", file=sys.stderr)
    sys.exit(1)
PY
if [ "$status" = 0 ]; then
    echo "vendor/mcap is mcap 0.26.0 with exactly the changes of PATCH.md"
fi
exit "$status"
