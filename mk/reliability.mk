# reliability (issue 14): the cost of the tables invariant check, and the fuzz loops.
#
#   make bench-invariants          check cost on bunny 1024² next to one synth step (one JSON line)
#   make fuzz FUZZ_SECONDS=600     every reader's mutation loop for FUZZ_SECONDS each
#                                  (FUZZ_READERS picks some: obj gltf render tables tables_raw safetensors onnx pickle style)
.PHONY: bench-invariants fuzz
INVARIANTS_RES ?= 1024
bench-invariants: build
	@u=$$($(BIN)/unwrap $(ASSETS)/meshes/stanford-bunny.obj --resolution $(INVARIANTS_RES) --cache-dir $(CACHE)); \
	obj=$$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["obj"])' "$$u"); \
	p=$$($(BIN)/precompute "$$obj" --resolution $(INVARIANTS_RES) --levels 6 --cache-dir $(CACHE)); \
	path=$$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["path"])' "$$p"); \
	$(CARGO) bench -q --bench invariants -- "$$path" $(WEIGHTS) 3

FUZZ_SECONDS ?= 60
FUZZ_READERS ?= obj gltf render tables tables_raw safetensors onnx pickle style
# Each reader runs in its own process under a 2 GB address-space cap (ulimit -v); an input
# over 10 s fails the loop. One JSON line per reader (inputs, read, refused, seed).
FUZZ_MEMORY_KB ?= 2097152
fuzz:
	$(CARGO) test --release --test reliability_fuzz --no-run
	@for r in $(FUZZ_READERS); do echo "fuzz: $$r for $(FUZZ_SECONDS) s" >&2; \
	  last=$$(mktemp -p /dev/shm 2>/dev/null || mktemp); \
	  ( ulimit -v $(FUZZ_MEMORY_KB); SURFTEX_FUZZ_READER=$$r SURFTEX_FUZZ_SECONDS=$(FUZZ_SECONDS) RAYON_NUM_THREADS=1 \
	    SURFTEX_FUZZ_LAST=$$last $(CARGO) test -q --release --test reliability_fuzz -- --ignored --nocapture fuzz_for_seconds ) \
	    | grep '^{' || { mkdir -p tests/fuzz_corpus/$$r; cp $$last tests/fuzz_corpus/$$r/crash-last-$$(date +%s); \
	                     echo "fuzz: $$r failed; its last input is in tests/fuzz_corpus/$$r/" >&2; rm -f $$last; exit 1; }; \
	  rm -f $$last; \
	done
