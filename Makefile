# The two set-up commands of README.md: `make demo` and `make test`.
# Both install everything they need (apt packages, the Python venv, the Rust build) first.
.PHONY: setup demo test validate bench lint

setup:
	bash scripts/setup.sh

demo: setup
	.venv/bin/tsunamisph demo --out out/demo

test: setup
	bash scripts/test.sh

validate: setup
	bash scripts/validate.sh

bench: setup
	.venv/bin/tsunamisph bench

lint: setup
	bash scripts/lint.sh
