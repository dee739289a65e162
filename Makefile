# kennel: `make demo` generates the default dataset (shortened) and a preview;
# `make test` runs the lints, the Rust tests and the Python loader check.
SHELL := /bin/bash
CARGO ?= cargo
OUT ?= kennel-out
DEMO_FRAMES ?= 10
PY ?= python3
# mimalloc keeps freed memory instead of handing it back to the kernel 10 ms
# later: each frame reuses its 0.5 GB of buffers instead of faulting in
# zeroed pages (kennel bench: 0.614-0.622 -> 0.631-0.649 frames/s, peak
# memory +5 %). A value in the environment wins.
export MIMALLOC_PURGE_DELAY ?= -1

.PHONY: demo test deps lint rust-test pycheck bench gpu-kit clean

# System packages: Python 3 with numpy for the loader check, and a Vulkan
# driver for the wgpu renderer (rig.renderer = "wgpu") and its tests: Mesa's
# lavapipe (mesa-vulkan-drivers) runs Vulkan on the CPU; cmake and nasm
# build the vendored libjpeg-turbo (the JPEG encoder) with its SIMD code.
# apt-get needs root: through sudo when make does not run as root
SUDO ?= $(shell [ "$$(id -u)" -eq 0 ] || echo sudo)
APT = $(SUDO) apt-get

deps:
	@command -v $(CARGO) >/dev/null || { echo "kennel needs a Rust toolchain (cargo, rustc >= 1.85): see https://rustup.rs"; exit 1; }
	@command -v cc >/dev/null || { $(APT) update -qq && $(APT) install -y -qq gcc libc6-dev; }
	@command -v $(PY) >/dev/null || { $(APT) update -qq && $(APT) install -y -qq python3 python3-pip; }
	@$(PY) -c 'import numpy' 2>/dev/null || $(PY) -m pip install -q numpy 2>/dev/null || { $(APT) update -qq && $(APT) install -y -qq python3-numpy; }
	@command -v cmake >/dev/null && command -v nasm >/dev/null || { $(APT) update -qq && $(APT) install -y -qq cmake nasm; }
	@ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1 || ls /usr/share/vulkan/icd.d/nvidia_icd.json >/dev/null 2>&1 || { $(APT) update -qq && $(APT) install -y -qq mesa-vulkan-drivers; }

# --resume finishes an interrupted demo; a demo OUT made by another build
# (an older checkout) is made again, since its files are that build's
# (a complete OUT takes any build's --resume and keeps its frames)
demo: deps
	$(CARGO) build --release
	@if [ -x target/release/kennel ] && [ -f "$(OUT)/dataset.json" ] && [ -f "$(OUT)/.kennel/build" ] && \
	    [ "$$(sha256sum target/release/kennel | cut -d' ' -f1)" != "$$(tr -d '[:space:]' < "$(OUT)/.kennel/build")" ]; then \
	    echo "$(OUT) was made by another kennel build: making it again"; rm -rf -- "$(OUT)"; fi
	./target/release/kennel generate --out "$(OUT)" --frames $(DEMO_FRAMES) --resume
	./target/release/kennel validate "$(OUT)"
	./target/release/kennel preview "$(OUT)" --sequence 1 --frame 0 -o "$(OUT)/preview.png"

lint:
	@$(CARGO) fmt --version >/dev/null 2>&1 || rustup component add rustfmt
	@$(CARGO) clippy --version >/dev/null 2>&1 || rustup component add clippy
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings

rust-test:
	$(CARGO) test --workspace

# A small generated dataset read as users read it: the SurroundOcc / EFFOcc
# loaders' numpy and pickle calls (Python), and the OCam calibration as
# OCamCalib's C reader takes it apart (cc: Rust's linker needs one anyway).
# It runs the kennel binary the tests built (`cargo test` builds it with the
# dev-dependencies' features; `cargo run` would rebuild burn and rapier with
# other features, minutes on two cores).
pycheck:
	rm -rf target/pycheck
	$(CARGO) test --workspace --no-run -q
	$${CARGO_TARGET_DIR:-target}/debug/kennel generate --config configs/tiny.toml --out target/pycheck
	$(PY) tests/python/check_loaders.py target/pycheck lidar
	# the same with labels in the gravity grid (lidar2grid tilts the points)
	rm -rf target/pycheck-gravity
	sed 's/^grid_frame = "lidar"/grid_frame = "gravity"/' configs/tiny.toml > target/tiny-gravity.toml
	$${CARGO_TARGET_DIR:-target}/debug/kennel generate --config target/tiny-gravity.toml --out target/pycheck-gravity
	$(PY) tests/python/check_loaders.py target/pycheck-gravity gravity
	$(CC) -std=c99 -Wall -o target/ocam_read tests/c/ocam_read.c
	target/ocam_read target/pycheck/sequences/*/calib/pal_ocam.txt

test: deps lint rust-test pycheck

bench: deps
	$(CARGO) build --release
	./target/release/kennel bench

# What scripts/gpu_bench.sh needs on a GPU machine without a toolchain or
# network: the release binaries (stripped) and Debian's Vulkan loader packages.
gpu-kit: deps
	$(CARGO) build --release
	$(CARGO) build --release -p kennel-render --example sensor_bench --example texture_bench
	mkdir -p .devbin .gl
	cp target/release/kennel target/release/examples/sensor_bench target/release/examples/texture_bench .devbin/
	strip .devbin/*
	cd .gl && apt-get download libvulkan1 libegl1 libglvnd0 libopengl0 libgl1 libglx0 libgles2

clean:
	rm -rf $(OUT) target/pycheck target/pycheck-gravity .devbin .gl gpu-bench-out
