#!/usr/bin/env bash
# All tests of maizedem, from a clean clone: Rust (every crate), the C program against the
# C ABI, the FMU through fmpy (pytest). Installs what it needs: cargo builds into target/,
# Python packages into .venv/ from python/requirements.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
t0=$SECONDS
step() { echo; echo "== $* ($((SECONDS - t0)) s)"; }

step "lab has no import circle among its files"
python3 tests/import_circles.py lab/src

step "core builds no_std (default features)"
cargo build -p maizedem-core

step "Rust tests (all crates)"
cargo test --workspace

step "core's tests on their own, with 1, 2, 3 threads giving the same bits (feature parallel)"
cargo test -p maizedem-core --features parallel

step "benchmark example still builds"
cargo build --release -p maizedem-core --features std --example bench_stalk

step "C program against include/maizedem.h"
bash tests/c/run.sh

step "FMU build"
cargo run --release -p maizedem-fmu --bin build-fmu -- out/fmu

step "Python environment"
bash python/setup_venv.sh

step "fmpy tests"
.venv/bin/python -m pytest -q tests

echo
echo "all tests passed in $((SECONDS - t0)) s"
