# The two set-up commands of README.md: `make demo` and `make test`.
# Both install everything they need (apt packages, the Python venv, the Rust build) first.
.PHONY: setup demo test validate bench lint

setup:
	bash scripts/setup.sh

# The demo ends with a photorealistic frame: Blender (bpy, ~374 MB) goes into .venv-blender
# first; without it the demo still runs and says how to add the frame.
demo: setup
	.venv/bin/tsunamisph render --install-blender || echo "demo: Blender could not be installed; the photorealistic frame will be skipped"
	.venv/bin/tsunamisph demo --out out/demo

test: setup
	bash scripts/test.sh

validate: setup
	bash scripts/validate.sh

bench: setup
	.venv/bin/tsunamisph bench

lint: setup
	bash scripts/lint.sh
