# v2x_perception: the two set-up commands and friends. Everything lives under build/ (git-ignored).
#   make test   install what is missing, build, run every test (last line: N passed, N failed)
#   make demo   install what is missing, build, run the pedestrian-crossing demo headless
#   make bench  install what is missing, build, run the benchmarks
SHELL := /bin/bash
SCENARIO ?= mixed

.PHONY: all deps build test demo bench clean
all: build

deps:
	@tools/step "install dependencies (apt, idempotent)" tools/install-deps

build: deps
	@mkdir -p build
	@tools/step "catkin build of build/ws (with tests)" tools/build

test: build
	@tools/step "run all tests" tools/run-tests

demo: build
	@tools/step "pedestrian-crossing demo ($(SCENARIO))" tools/run-demo $(SCENARIO)

bench: build
	@tools/step "benchmarks" tools/run-bench

clean:
	rm -rf build
