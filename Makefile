# surftex: build, test, demo and benchmarks. See README.md.
SHELL := /bin/bash
CARGO ?= cargo
BIN := target/release

.PHONY: build test
build:
	$(CARGO) build --release --bins

test: build
	$(CARGO) test --release

# Each stage keeps its targets (benchmarks, set-up) in mk/<stage>.mk.
include $(sort $(wildcard mk/*.mk))
