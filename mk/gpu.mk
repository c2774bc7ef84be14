# GPU engine (issue 10): `make bench-gpu`, one command on a fresh machine with a GPU (set-up
# included: lavapipe only where no Vulkan driver is present, the default weights, torch from
# PyPI into the same venv as bench-synth; its wheel brings CUDA). Prints s/step of the bunny at
# GPU_SIZES on the GPU engine, the CPU engine and PyTorch's dense 2D step at the same pixel count
# (on cuda where torch sees a GPU), as ratios, and the GPU memory, with the card's name beside
# every figure. On lavapipe: `make bench-gpu GPU_SIZES=64 GPU_STEPS=3` (correctness + timings).
# See docs/gpu.md.
GPU_SIZES ?= 256 1024
GPU_STEPS ?= 20
GPU_CPU_STEPS ?= 2

.PHONY: bench-gpu
bench-gpu: vulkan $(WEIGHTS) $$(SYNTH_VENV)/.torch-installed
	$(CARGO) build --release --bins
	GPU_SIZES="$(GPU_SIZES)" GPU_STEPS=$(GPU_STEPS) GPU_CPU_STEPS=$(GPU_CPU_STEPS) \
	  benches/gpu.sh $(SYNTH_BIN) $(SYNTH_VENV)/bin/python $(WEIGHTS) $(CACHE)
