# make demo — install everything into .venv and run the main job
# make test — install everything into .venv and run the C++ and Python tests
# make docs — build the documentation site (MkDocs, strict: a warning is an error) into site/
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
JOBS ?= 2
export CMAKE_BUILD_PARALLEL_LEVEL := $(JOBS)
export CMAKE_GENERATOR := Ninja

.PHONY: demo test install sysdeps cpp-test py-test docs lint format bench clean

# The main job: every scenario of the paper with MPIC, IC and clamped IC on the MuJoCo arm; figures + REPORT.md.
RESULTS ?= results
demo: install
	$(VENV)/bin/mpic reproduce --out $(RESULTS)
	@echo "open $(RESULTS)/REPORT.md"

test: install cpp-test py-test

# Debian packages the build needs (the machine is root-capable; CI starts from a bare image).
sysdeps: .make/sysdeps
.make/sysdeps:
	@missing=""; for p in cmake ninja-build g++ libgtest-dev ccache clang-format python3-venv xvfb libgl1-mesa-dri libglx-mesa0; do \
	  dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then echo "installing:$$missing"; apt-get update -qq && apt-get install -y -qq $$missing; fi
	@mkdir -p .make && touch $@

$(VENV)/.deps: requirements-build.txt constraints.txt | sysdeps
	python3 -m venv $(VENV)
	$(PY) -m pip install -q -c constraints.txt pip
	$(PY) -m pip install -q -c constraints.txt -r requirements-build.txt
	@touch $@

install: $(VENV)/.deps
	$(PY) -m pip install -q --no-build-isolation --no-deps .

cpp-test: $(VENV)/.deps
	cmake -S . -B build/cpp -DMPIC_BUILD_PYTHON=OFF -DPython_EXECUTABLE="$(abspath $(PY))" > build-cpp-configure.log \
	  || { cat build-cpp-configure.log; exit 1; }
	cmake --build build/cpp
	ctest --test-dir build/cpp --output-on-failure -j $(JOBS)

py-test: install
	$(PY) -m pytest -q

# The reference pages are generated (python -m mpic.docs --write docs/reference; the tests check them current).
docs: install
	$(VENV)/bin/mkdocs build --strict --site-dir site
	@echo "open site/index.html"

lint: $(VENV)/.deps
	clang-format --dry-run -Werror $$(git ls-files '*.cpp' '*.hpp')
	$(PY) -m ruff check python tests examples benchmarks

format: $(VENV)/.deps
	clang-format -i $$(git ls-files '*.cpp' '*.hpp')
	$(PY) -m ruff check --fix python tests examples benchmarks

bench: install
	$(PY) benchmarks/bench_mpic.py
	$(PY) benchmarks/bench_sim.py
	$(PY) benchmarks/bench_qp.py
	$(PY) benchmarks/bench_contract.py
	$(PY) benchmarks/bench_limits.py
	$(PY) benchmarks/bench_margin.py
	$(PY) benchmarks/bench_contact.py
	$(PY) benchmarks/bench_passivity.py
	$(PY) benchmarks/bench_replay.py
	$(PY) benchmarks/bench_replay.py --every-run
	$(PY) benchmarks/bench_budget.py
	$(PY) benchmarks/bench_franka.py

clean:
	rm -rf build .make build-cpp-configure.log site
