# GPU engine (issue 10): `make bench-gpu`, one command on a fresh machine with a GPU (set-up
# included: lavapipe only where no Vulkan driver is present, the default weights, torch from
# PyPI into the same venv as bench-synth; its wheel brings CUDA). Prints s/step of the bunny at
# GPU_SIZES on the GPU engine, the CPU engine and PyTorch's dense 2D step at the same pixel count
# (on cuda where torch sees a GPU), as ratios, and the GPU memory, with the card's name beside
# every figure. On lavapipe: `make bench-gpu GPU_SIZES=32 GPU_STEPS=2 GPU_CPU_STEPS=1`.
# `make gpu-memory` (no GPU needed): the GPU engine's device memory for the bunny at
# GPU_MEMORY_RES from its plan alone (the sum of the buffers it allocates), beside the layout
# before buffers were shared. See docs/gpu.md.
GPU_SIZES ?= 256 1024
GPU_STEPS ?= 20
GPU_CPU_STEPS ?= 2
# torch for drivers older than the CUDA 13 of SYNTH_TORCH's wheel (PyPI's CUDA 12 wheels).
GPU_TORCH_CU12 ?= torch==2.7.1

# No make prerequisites: benches/gpu.sh does the set-up itself (Rust may not even be installed,
# so $(CARGO) cannot be assumed), in order, and says what it installs.
.PHONY: bench-gpu
bench-gpu:
	CARGO="$(CARGO)" CACHE="$(CACHE)" WEIGHTS="$(WEIGHTS)" WEIGHTS_VGG16_BLAKE3=$(WEIGHTS_VGG16_BLAKE3) ASSETS="$(ASSETS)" \
	  SYNTH_VENV="$(SYNTH_VENV)" SYNTH_TORCH="$(SYNTH_TORCH)" GPU_TORCH_CU12="$(GPU_TORCH_CU12)" \
	  GPU_SIZES="$(GPU_SIZES)" GPU_STEPS=$(GPU_STEPS) GPU_CPU_STEPS=$(GPU_CPU_STEPS) benches/gpu.sh

GPU_MEMORY_RES ?= 1024
.PHONY: gpu-memory
gpu-memory: build $(WEIGHTS)
	@u=$$($(BIN)/unwrap $(ASSETS)/meshes/stanford-bunny.obj --resolution $(GPU_MEMORY_RES) --cache-dir $(CACHE)); \
	obj=$$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["obj"])' "$$u"); \
	p=$$($(BIN)/precompute "$$obj" --resolution $(GPU_MEMORY_RES) --levels 6 --cache-dir $(CACHE)); \
	path=$$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["path"])' "$$p"); \
	$(CARGO) bench -q --bench gpu_memory -- "$$path" $(WEIGHTS)
