# The README's two commands: `make demo` (set up + main job) and `make test` (set up + tests).
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
MDSPH := $(VENV)/bin/mdsph

.PHONY: setup demo test bench clean-runs config-reference

setup:
	@bash scripts/bootstrap.sh
	@# the editable install leaves our own modules uncompiled (pip compiles only wheels' files), and
	@# with PYTHONDONTWRITEBYTECODE set every process compiled all ~100 of them again: 0.1 s a process
	@$(PY) -m compileall -q -j 0 cli mdsph mdprops sphsolver pipeline >/dev/null
	@# every run loads the kernels from numba's cache, none compiles them in-process (a compiling
	@# process runs other fastmath machine code: round-off apart from all later runs)
	@$(PY) scripts/warm_kernels.py

demo: setup
	@bash scripts/demo.sh

test: setup
	@$(VENV)/bin/lint-imports --no-cache
	@$(PY) -m pytest -q

bench: setup
	@bash benchmarks/quiet_window.sh

config-reference: setup
	@$(MDSPH) config-reference

clean-runs:
	rm -rf runs
