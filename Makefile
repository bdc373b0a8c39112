# finken's developer entry points. `make help` lists them.
#
#   make run    the main job: a paper scenario, built in, writing a log and a summary
#   make test   every test: Rust, the no_std firmware build, the C harness, Python

SHELL := bash
.SHELLFLAGS := -euo pipefail -c
export CARGO_TERM_COLOR ?= never
VENV ?= .venv
OUT ?= out

.PHONY: help run test setup lint test-rust test-firmware test-c test-python

help: ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | sed 's/:.*## /\t/'

run: ## the main job: the built-in default paper scenario -> out/run.mcap and out/summary.json
	@mkdir -p $(OUT)
	cargo run -q --release -p finken-sim --bin finken -- run --out $(OUT)/run.mcap --summary $(OUT)/summary.json

test: setup lint test-rust test-firmware test-c test-python ## every test (what CI runs)
	@echo "make test: all checks passed"

setup: ## install what the tests need: rustup components and target
	rustup component add rustfmt clippy >/dev/null 2>&1 || true
	rustup target list --installed | grep -qx thumbv7em-none-eabihf || rustup target add thumbv7em-none-eabihf || true

lint: ## rustfmt, clippy -D warnings, rustdoc -D warnings
	cargo fmt --all -- --check
	cargo clippy -q --workspace --all-targets --all-features -- -D warnings
	RUSTDOCFLAGS="-D warnings" cargo doc -q --workspace --no-deps --all-features

test-rust: ## cargo test for the workspace (Python crate excluded)
	cargo test -q --workspace --all-features

test-firmware: ## finken-core for thumbv7em-none-eabihf, and its .text size
	scripts/firmware-build.sh

test-c: ## the C harness against the static library and the generated header
	scripts/c-harness.sh

test-python: ## pytest for the Python package, in a venv
	scripts/python-tests.sh
