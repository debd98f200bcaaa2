"""Check that the extension build and `cargo test --workspace` resolve the same crate features.

`make test` builds the Python extension (maturin, package griprace-bindings) and then runs
`cargo test --workspace` in the same target directory. Cargo compiles a dependency once per
feature set, so a feature that only the test build turns on (through a dev-dependency) makes it
compile that crate, and every crate above it, a second time. bindings/Cargo.toml pins those
features (the cargo-hakari "workspace-hack" pattern); this script fails, naming the crate and the
features, when a dependency change brings a new difference. Reads `cargo tree`; compiles nothing.
A heuristic: `cargo tree` does not tell host (build-script, proc-macro) units from target ones,
so the features of a crate are compared as the union over both; a difference only between a
host and a target copy goes unnoticed (one such crate, raw-cpuid, is still built twice).

Usage: python3 scripts/check_feature_pins.py
"""

from __future__ import annotations

import re
import subprocess
import sys

LINE = re.compile(r"(\S+ v\S+)(?: \(.*?\))? \[(.*)\]")


def features(*args: str) -> dict[str, set[str]]:
    """Resolved features per `name version` of `cargo tree ARGS`."""
    out = subprocess.run(
        ["cargo", "tree", "--prefix", "none", "-f", "{p} [{f}]", *args],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    found: dict[str, set[str]] = {}
    for line in out.splitlines():
        m = LINE.match(line.strip().replace(" (*)", ""))
        if m:
            found.setdefault(m.group(1), set()).update(f for f in m.group(2).split(",") if f)
    return found


def main() -> int:
    ext = features("-p", "griprace-bindings", "-e", "normal,build")
    tests = features("--workspace", "-e", "normal,build,dev")
    bad = [(k, sorted(tests.get(k, set()) - v)) for k, v in ext.items() if v != tests.get(k)]
    for crate, extra in bad:
        print(f"{crate}: the test build adds features {extra}; pin them in bindings/Cargo.toml")
    if not bad:
        print(f"feature pins: the extension's {len(ext)} crates resolve as in the test build")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
