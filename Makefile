# wheelsight: the two README commands (make demo, make test) and their parts.
# Every target that builds first makes sure the Debian packages are present.

BUILD_DIR ?= build
JOBS ?= $(shell nproc)
DEMO_OUT ?= out/demo

# Debian 12 (bookworm) packages the project builds, tests and runs with.
DEB_PACKAGES := build-essential cmake ninja-build pkg-config \
  libopencv-dev libopencv-contrib-dev libeigen3-dev libembree-dev libglm-dev \
  libtinygltf-dev nlohmann-json3-dev libstb-dev libcli11-dev libtbb-dev libdeflate-dev \
  libgtest-dev libgmock-dev libbenchmark-dev \
  libfreenect-dev libfreenect-bin libopenni2-dev parallel \
  chromium

.PHONY: deps build demo test clean fuzz-deps fuzz test-asan bench-deps

# Idempotent: installs only what is missing; no network use when all is there.
deps:
	@missing=$$(for p in $(DEB_PACKAGES); do \
	  dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q "install ok installed" || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "make deps: installing:" $$missing; \
	  SUDO=$$( [ "$$(id -u)" -eq 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	else echo "make deps: all Debian packages present"; fi

build: deps
	@cmake -S . -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
	@cmake --build $(BUILD_DIR) -j $(JOBS)

demo: build
	@$(BUILD_DIR)/tools/wheelsight run --out $(DEMO_OUT)

test: build
	@cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS)

clean:
	rm -rf $(BUILD_DIR)

# ---- Hardening (docs/hardening.md) ----------------------------------------
# make fuzz: libFuzzer + ASan + UBSan build in build-fuzz/, every target run
# FUZZ_SECONDS (default 60) each; fails on any finding.
FUZZ_BUILD_DIR ?= build-fuzz
FUZZ_SECONDS ?= 60
FUZZ_CXX ?= clang++-14
FUZZ_PACKAGES := clang-14 libclang-rt-14-dev libfuzzer-14-dev
FUZZ_TARGETS ?= fuzz_gltf fuzz_glb fuzz_trajectory fuzz_sequence_manifest fuzz_tum_list \
  fuzz_image fuzz_fakenect_pgm fuzz_detections_jsonl
# The live-source readers (they need the live and sensors libraries, which
# must build with clang 14: fuzz/CMakeLists.txt); FUZZ_LIVE=0 leaves them out.
FUZZ_LIVE ?= 1
ifeq ($(FUZZ_LIVE),1)
FUZZ_TARGETS += fuzz_stereo_calib fuzz_fakenect_index
endif

# Optional, never part of deps/test: Open3D for the plane-fit comparison
# (tools/bench_plane_open3d.py, docs/detect.md "RANSAC plane fit against Open3D").
BENCH_PACKAGES := python3-open3d python3-numpy
bench-deps:
	@missing=$$(for p in $(BENCH_PACKAGES); do \
	  dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q "install ok installed" || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "make bench-deps: installing:" $$missing; \
	  SUDO=$$( [ "$$(id -u)" -eq 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	else echo "make bench-deps: all Debian packages present"; fi

# Same idempotent mechanism as deps, for the clang toolchain.
fuzz-deps:
	@missing=$$(for p in $(FUZZ_PACKAGES); do \
	  dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q "install ok installed" || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "make fuzz-deps: installing:" $$missing; \
	  SUDO=$$( [ "$$(id -u)" -eq 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	else echo "make fuzz-deps: clang toolchain present"; fi

fuzz: deps fuzz-deps
	@CXX=$(FUZZ_CXX) cmake -S . -B $(FUZZ_BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DCMAKE_CXX_COMPILER=$(FUZZ_CXX) -DWHEELSIGHT_FUZZ=ON \
	  -DWHEELSIGHT_FUZZ_LIVE=$(if $(filter 1,$(FUZZ_LIVE)),ON,OFF) >/dev/null
	@cmake --build $(FUZZ_BUILD_DIR) -j $(JOBS) --target fuzz_all
	@fuzz/run_fuzz.sh $(FUZZ_BUILD_DIR) $(FUZZ_SECONDS) $(FUZZ_TARGETS)

# make test-asan: the test suite built with AddressSanitizer + UBSan
# (WHEELSIGHT_SANITIZE) in build-asan/, LeakSanitizer on, any report fails
# the test. ASAN_CTEST_EXCLUDE drops the slowest end-to-end tests, and the
# OpenNI2 no-device test whose leaks are inside OpenNI2's unloaded drivers
# (docs/hardening.md); they run unsanitized in `make test`. tests/sanitizers/lsan.supp holds the only
# suppressions (third-party leaks, each documented there).
ASAN_BUILD_DIR ?= build-asan
# Which test executables to build and run sanitized (default: all of them).
# CI runs a reduced set to stay well inside its time limit (see .ci/run).
ASAN_TARGETS ?= all
ASAN_CTEST_EXCLUDE ?= ReportBrowser\.|Merge\.TwoShards|Study\.Sweeps|SceneBuilder\.(SameSpec|Trajectories|ShippedSuite|HazardsPerType|LoadsThrough|EveryType)|KinectWall\.|KinectRange\.|KinectMaterials\.|KinectV1\.Sunlight|LiveOpenNi2\.NoDevice
ASAN_ENV := ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:detect_stack_use_after_return=0:check_initialization_order=1 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  LSAN_OPTIONS=suppressions=$(CURDIR)/tests/sanitizers/lsan.supp:print_suppressions=0

test-asan: deps
	@cmake -S . -B $(ASAN_BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release -DWHEELSIGHT_SANITIZE=ON >/dev/null
	@$(ASAN_ENV) cmake --build $(ASAN_BUILD_DIR) -j $(JOBS) --target $(ASAN_TARGETS)
	@cd $(ASAN_BUILD_DIR) && $(ASAN_ENV) ctest --output-on-failure -j $(JOBS) -E '$(ASAN_CTEST_EXCLUDE)|_NOT_BUILT'
