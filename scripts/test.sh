#!/usr/bin/env bash
# The project's test command (README): installs and builds what is missing, then runs
#   1. Rust: rustfmt check, clippy with warnings denied, unit and property tests;
#   2. end-to-end tests with the real OpenFOAM and LIGGGHTS (pytest, tests/).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
bash scripts/setup.sh
. scripts/rust_flags.sh   # the flags setup.sh built with, so that cargo does not rebuild

echo "== Rust: fmt, clippy, tests"
cargo fmt --all -- --check
cargo clippy --release --workspace --all-targets -q -- -D warnings
cargo test --release --workspace -q 2>&1 | tail -n 40

echo "== End-to-end (OpenFOAM + LIGGGHTS)"
. scripts/env.sh
/usr/bin/python3 -m pytest -q -p no:cacheprovider tests "$@"
