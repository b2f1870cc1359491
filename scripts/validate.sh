#!/usr/bin/env bash
# The long validation against experiments: every check in validation/ prints its error and
# draws its comparison plot into docs/validation/ (see docs/validation.md).
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$PWD/.venv/bin:$PATH"
.venv/bin/python -m validation.run_all "$@"
