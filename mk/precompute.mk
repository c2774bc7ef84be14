# precompute (issue 3): the benchmark (teapot and bunny at 1024² and 2048², see
# benches/precompute.sh and docs/precompute-format.md).
.PHONY: bench-precompute
bench-precompute:
	$(CARGO) build --release --bin unwrap --bin precompute --bin inspect
	benches/precompute.sh
