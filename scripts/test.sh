#!/usr/bin/env bash
# Every test: the Rust workspace (cargo test --workspace --release), then the Python package's
# tests (scripts/test-python.sh). Arguments go to cargo test.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
echo "== cargo test --workspace --release"
cargo test --workspace --release "$@"
bash scripts/test-python.sh
