# impgen: `make demo` and `make test` do all the set-up on a fresh machine.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
CC ?= cc
CFLAGS_STRICT := -std=c99 -O2 -Wall -Wextra -pedantic -Werror

.PHONY: all demo test test-quick test-campaign bench bench-scaling bench-embedded bench-tank firmware mathf-exhaustive generated firmware-gcc clean

all: test

# Three markers, each a superset of the one before and each redone when pyproject.toml
# changes: .installed (the package and its run-time dependencies: all make demo needs),
# .test (the test extra, about 1.5 GB: pinocchio, mujoco, zig, ...), .bench (the bench
# extra). A venv made by make demo grows in place when make test runs later.
$(BIN)/.installed: pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e .
	touch $@

$(BIN)/.test: $(BIN)/.installed pyproject.toml
	$(BIN)/pip install -q -e '.[test]'
	touch $@

$(BIN)/.bench: $(BIN)/.test pyproject.toml
	$(BIN)/pip install -q -e '.[test,bench]'
	touch $@

# Compile the example spec, build a firmware-style program that links the generated C,
# run it, and say where everything is.
demo: $(BIN)/.installed
	$(BIN)/impgen check specs/planar2.yaml
	$(BIN)/impgen compile specs/planar2.yaml
	mkdir -p build/demo
	$(CC) $(CFLAGS_STRICT) -Igenerated/planar2 -o build/demo/demo_planar2 \
	    examples/demo_planar2.c generated/planar2/planar2.c -lm
	./build/demo/demo_planar2
	@echo
	$(CC) $(CFLAGS_STRICT) -Igenerated/planar2 -o build/demo/firmware_loop_planar2 \
	    examples/firmware_loop_planar2.c generated/planar2/planar2.c -lm
	./build/demo/firmware_loop_planar2
	@echo
	@echo "Generated C, header, manifest, make fragment, CMake file and C++ header: generated/planar2/"
	@echo "Demo programs: examples/demo_planar2.c (scripted trajectory, time per call) and"
	@echo "examples/firmware_loop_planar2.c (closed loop on a simulated plant), in build/demo/"

# The suite on every core (pytest-xdist: about 1400 independent tests, each compiling its
# own C; the session checks run in every worker), under ten minutes on two cores: all but
# the campaign (below).
test: $(BIN)/.test
	$(BIN)/python -m pytest -n auto -m "not campaign"

# The long campaigns left out of make test: the same checks on the largest arms (8 to 12
# joints), 10^4-tick observer traces, every OpenBLAS kernel on one and two threads, the
# 7-DOF real arms against a wall, the UR5 pump in MuJoCo (about ten minutes on two cores;
# CI runs it after make test).
test-campaign: $(BIN)/.test
	$(BIN)/python -m pytest -n auto -m campaign

# The quick tier: every stage on the two smallest example arms and one small random arm,
# without the slow tests and the Pinocchio and MuJoCo comparisons (110-130 s of CPU: about a
# minute on two cores). One test file per worker, so that a file's compiled arms are built
# once.
test-quick: $(BIN)/.test
	$(BIN)/python -m pytest -n auto --dist loadfile -m "not slow and not pinocchio and not mujoco"

# Benchmarks (not part of the tests): impgen against Pinocchio C++, adam's CasADi route and
# the straightforward CasADi route, then a scaling run (bench/run.py), then the embedded
# table (bench/embedded.py). The first run compiles the Pinocchio peer once (a few minutes
# on 2 cores) into build/bench/pinocchio/, reused while its source, compiler and flags stay
# the same. Every table is written to build/bench/ as soon as it is measured.
bench: $(BIN)/.bench
	$(BIN)/python bench/run.py
	$(BIN)/python bench/embedded.py

# The scaling run alone, with chains counted up to 24 joints and the growth fits (the
# instructions of each redundant law's forms): build/bench/scaling.md (about 10 minutes).
bench-scaling: $(BIN)/.bench
	$(BIN)/python bench/run.py --scaling-only

# The generated functions on an emulated Cortex-M4F and M7 (instructions, stack, .text) and
# the CasADi float peer on the M4F: build/bench/embedded.md (a few minutes).
bench-embedded: $(BIN)/.test
	$(BIN)/python bench/embedded.py

# The energy tank of the stateful step over 10^4 randomized switching runs of planar2's
# target model (make test runs 200; 2 to 10 minutes on an idle core, 126 s on the last
# machine measured), then the closed loop's pump scenarios (impgen's plant and MuJoCo, with
# and without the tank, about a minute more): build/bench/tank/tank.md.
bench-tank: $(BIN)/.test
	$(BIN)/python bench/tank.py

# The bare-metal UR5 loop (examples/firmware/ur5_m4f.c: ur5_nonlinear's stateful step, a
# command switched during the loop, the tank printed): 1 s at 1 kHz on an emulated
# Cortex-M4F in single precision, against the same source on the host in double; then the
# same loop on ur5_nonlinear with a momentum observer, the tool pushed, its f_ext printed
# against the push (docs/firmware.md, "A bare-metal loop"). Builds into build/firmware/.
firmware: $(BIN)/.test
	$(BIN)/python examples/firmware/run.py

# The generated C through its make fragment with the compiler firmware engineers use, where
# it is installed (Debian: apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi);
# make test cross-compiles with zig from pip instead (see docs/firmware.md).
firmware-gcc: $(BIN)/.test
	@if command -v arm-none-eabi-gcc >/dev/null 2>&1; then \
	    $(MAKE) --no-print-directory -f examples/firmware_gcc.mk SPEC=planar2 && \
	    $(BIN)/impgen compile specs/ur5.yaml --precision single -o build/ur5-single >/dev/null && \
	    $(MAKE) --no-print-directory -f examples/firmware_gcc.mk SPEC=ur5 GEN=build/ur5-single \
	        ARM_EXTRA="-Wdouble-promotion -Wfloat-conversion"; \
	else \
	    echo "arm-none-eabi-gcc is not on PATH: nothing built (make test does not need it)"; \
	fi

# The single-precision math functions over all 2^32 inputs each (docs/precision.md; about
# half an hour of CPU, not part of make test, which runs a sweep of every 4099th float).
mathf-exhaustive: $(BIN)/.test
	$(BIN)/python bench/mathf_exhaustive.py

# Regenerate the committed output for every spec in specs/.
generated: $(BIN)/.test
	for s in specs/*.yaml; do $(BIN)/impgen compile $$s || exit 1; done

clean:
	rm -rf build generated/*/.build
