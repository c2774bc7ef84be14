# surftex: build, test, demo and benchmarks. See README.md.
SHELL := /bin/bash
CARGO ?= cargo
BIN := target/release

.PHONY: build test
build:
	$(CARGO) build --release --bins

test: build
	$(CARGO) test --release
