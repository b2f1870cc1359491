#!/usr/bin/env bash
# Formatting and lint gates: cargo fmt, cargo clippy -D warnings, ruff.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
cargo clippy --workspace --all-targets -q -- -D warnings
.venv/bin/ruff check python tests validation
.venv/bin/ruff format --check python tests validation
