#!/usr/bin/env bash
# The default test suite (what .ci/run calls): lint gates, Rust tests, the 2-rank MPI tests
# (scripts/test-mpi.sh, when Open MPI is installed), Python tests.
# Slow tests are excluded (they run with `make validate`). The report's browser test needs
# Chromium (scripts/setup-browser.sh, apt); here a missing browser fails that test.
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$PWD/.venv/bin:$PATH"
bash scripts/setup-browser.sh
export TSUNAMISPH_REQUIRE_BROWSER=1
bash scripts/lint.sh
cargo test --workspace -q 2>&1 | tail -n 40
bash scripts/test-mpi.sh
.venv/bin/python -m pytest -q tests
