#!/usr/bin/env bash
# The default test suite (what .ci/run calls): lint gates, Rust tests, Python tests.
# Slow validation runs are excluded (they run with `make validate`).
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$PWD/.venv/bin:$PATH"
bash scripts/lint.sh
cargo test --workspace -q 2>&1 | tail -n 40
.venv/bin/python -m pytest -q tests
