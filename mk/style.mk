# style transfer (issue 12): AO bake time and error, style-transfer s/step beside plain
# synthesis (see benches/style.sh).
.PHONY: bench-style
bench-style: $(WEIGHTS)
	$(CARGO) build --release --bins
	benches/style.sh $(BIN) $(WEIGHTS) $(CACHE)
