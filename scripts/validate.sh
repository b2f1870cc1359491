#!/usr/bin/env bash
# The long validation against experiments: every check in validation/ prints its error and
# draws its comparison plot into docs/validation/ (see docs/validation.md); then the slow tests
# (pytest -m slow: the wheel installed into a fresh environment runs the demo).
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$PWD/.venv/bin:$PATH"
.venv/bin/python -m validation.run_all "$@"
.venv/bin/python -m pytest -q -m slow tests
