# render: a Vulkan driver for headless rendering, and the render benchmark.
.PHONY: vulkan bench-render

# Install lavapipe (Mesa's CPU Vulkan driver) when no Vulkan ICD is present.
vulkan:
	@if compgen -G '/usr/share/vulkan/icd.d/*.json' >/dev/null || compgen -G '/etc/vulkan/icd.d/*.json' >/dev/null; then \
	  echo "vulkan: ICD present"; \
	else \
	  echo "vulkan: no Vulkan ICD, installing mesa-vulkan-drivers (lavapipe)"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq mesa-vulkan-drivers; \
	fi

# Time to render 8 views at 512² of the Stanford bunny (see benches/render.sh).
bench-render: vulkan
	$(CARGO) build --release --bin render
	benches/render.sh
