#!/usr/bin/env bash
# The long validation against experiments: every check in validation/ prints its error and
# draws its comparison plot into docs/validation/ (see docs/validation.md); then the slow tests
# (the absorbing inlet's solitary wave, an ignored Rust test; pytest -m slow: the
# wheel installed into a fresh environment runs the demo).
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$PWD/.venv/bin:$PATH"
.venv/bin/python -m validation.run_all "$@"
# The slow test records its figures for docs/boundaries.md (python -m validation.report absorbing_inlet).
TSUNAMISPH_RESULTS=validation/results cargo test --release -q -p tsph-run --test absorbing_inlet -- --ignored
.venv/bin/python -m pytest -q -m slow tests
