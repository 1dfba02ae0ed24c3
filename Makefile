# wheelsight: the two README commands (make demo, make test) and their parts.
# Every target that builds first makes sure the Debian packages are present.

BUILD_DIR ?= build
JOBS ?= $(shell nproc)
DEMO_OUT ?= out/demo

# Debian 12 (bookworm) packages the project builds, tests and runs with.
DEB_PACKAGES := build-essential cmake ninja-build pkg-config \
  libopencv-dev libopencv-contrib-dev libeigen3-dev libembree-dev libglm-dev \
  libtinygltf-dev nlohmann-json3-dev libstb-dev libcli11-dev libtbb-dev \
  libgtest-dev libgmock-dev libbenchmark-dev \
  libfreenect-dev libfreenect-bin libopenni2-dev \
  chromium

.PHONY: deps build demo test clean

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
