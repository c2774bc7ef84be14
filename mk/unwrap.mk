# unwrap: the benchmark of issue 2 (UV utilisation at 1024², bunny unwrap time and xatlas's share).
.PHONY: bench-unwrap
bench-unwrap:
	$(CARGO) build --release --bin unwrap
	benches/unwrap.sh
