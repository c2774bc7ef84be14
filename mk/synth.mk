# synth (issue 5): the benchmark against PyTorch. See benches/synth.sh.
# PyTorch comes from PyPI into a git-ignored venv. PyPI has no CPU-only torch wheel for x86-64
# Linux: the wheel brings its CUDA runtime packages along, but the baseline only ever runs on
# the CPU (torch.set_num_threads, no device is touched).
SYNTH_VENV  ?= .venv
SYNTH_TORCH ?= torch==2.15.0
SYNTH_BIN   := $(or $(CARGO_TARGET_DIR),target)/release

$(SYNTH_VENV)/.torch-installed:
	python3 -m venv $(SYNTH_VENV)
	$(SYNTH_VENV)/bin/pip install -q $(SYNTH_TORCH) numpy
	@touch $@

.PHONY: bench-synth
bench-synth: $(WEIGHTS) $(SYNTH_VENV)/.torch-installed
	$(CARGO) build --release --bins
	benches/synth.sh $(SYNTH_BIN) $(SYNTH_VENV)/bin/python $(WEIGHTS) $(CACHE)
