# unwrap: the benchmark of issue 2 (UV utilisation at 1024², bunny unwrap time and xatlas's share).
.PHONY: bench-unwrap
bench-unwrap:
	$(CARGO) build --release --bin unwrap
	benches/unwrap.sh
# The per-chart stretch bound (issue 11): format 4 (charts cut where their scale spans more than
# 2×) vs format 3 (uncut), same xatlas charts, at STRETCH_RES² (default 256): charts, used
# texels, texel footprint, area distortion (benches/unwrap_stretch.rs).
.PHONY: bench-unwrap-stretch
bench-unwrap-stretch:
	nice -n 5 $(CARGO) bench -q --bench unwrap_stretch
