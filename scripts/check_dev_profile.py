"""Check the dev profile's per-crate opt-levels in Cargo.toml against the dependency graph.

Cargo.toml compiles every dependency at opt-level 2 in the dev profile (`"*"`), which also wins
over `build-override`, and then sets opt-level 0 for the crates that only run at compile time
(proc macros, build scripts and their dependencies) and for a list of linked crates no test
runs. This script fails when a build-time crate is missing from the opt-level-0 list (a
dependency change brought a new proc macro, which would be optimised for nothing) or when the
file names a crate that is not in the graph (cargo only warns about those). Reads `cargo tree`
and `cargo metadata`; compiles nothing.

Usage: python3 scripts/check_dev_profile.py (Python 3.11+: tomllib)
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]


def cargo(*args: str) -> str:
    return subprocess.run(
        ["cargo", *args], check=True, capture_output=True, text=True, cwd=ROOT
    ).stdout


def names(*edges: str) -> set[str]:
    """Package names in `cargo tree` of the workspace over EDGES, for the host target."""
    out = cargo("tree", "--workspace", "--prefix", "none", "-f", "{p}", "-e", ",".join(edges))
    return {line.split()[0] for line in out.splitlines() if line.strip()}


def main() -> int:
    profile = tomllib.loads((ROOT / "Cargo.toml").read_text())["profile"]["dev"]["package"]
    unoptimised = {k for k, v in profile.items() if v.get("opt-level") == 0}
    build_time = names("normal", "build", "dev") - names("normal", "dev", "no-proc-macro")
    meta = json.loads(cargo("metadata", "--format-version", "1"))
    known = {p["name"] for p in meta["packages"]}
    missing = sorted(build_time - unoptimised)
    stale = sorted(k for k in profile if k != "*" and k not in known)
    for k in missing:
        print(f"Cargo.toml: build-time crate {k} is not in [profile.dev.package] at opt-level 0")
    for k in stale:
        print(f"Cargo.toml: [profile.dev.package] names {k}, which is not a dependency")
    if not (missing or stale):
        print(
            f"dev profile: the {len(build_time)} build-time crates are unoptimised, "
            f"{len(unoptimised) - len(build_time)} more by choice"
        )
    return 1 if missing or stale else 0


if __name__ == "__main__":
    sys.exit(main())
