# Thin entry points; the real build lives in CMake. Both README commands
# install missing Debian packages first, then configure and build.
PRESET ?= release
JOBS   ?= $(shell nproc)
BUILD  := build/$(PRESET)

# Lets ccache (when installed) reuse objects across clones in other folders.
export CCACHE_BASEDIR := $(CURDIR)

.PHONY: all deps configure build test demo bench asan format clean install package

all: build

deps:
	@bash deploy/install-deps.sh

configure: deps
	@cmake --preset $(PRESET) >/dev/null || cmake --preset $(PRESET)

build: configure
	@cmake --build $(BUILD) -j $(JOBS)

# The README's test command.
test: build
	@ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS) --timeout 600

# The README's main job: the end-to-end demo on the built-in synthetic workshop.
demo: build
	@bash tools/demo/run-demo.sh $(BUILD)

# cmake --install into PREFIX (default /usr/local; DESTDIR works as usual).
PREFIX ?= /usr/local
install: build
	@cmake --install $(BUILD) --prefix $(PREFIX)

# The Debian package: $(BUILD)/kerf_<version>_amd64.deb (docs/install.md).
package: build
	@cd $(BUILD) && cpack -G DEB

bench: build
	@bash bench/run-benchmarks.sh $(BUILD)

# The whole suite under ASan + UBSan, leaks included (docs/sanitizers.md).
# The test preset carries the sanitizer options and deploy/lsan.supp, which
# `ctest --test-dir` would not apply.
asan:
	@$(MAKE) build PRESET=asan
	@ctest --preset asan -j $(JOBS)

format:
	@git ls-files '*.h' '*.cc' | xargs clang-format -i

clean:
	@rm -rf build
