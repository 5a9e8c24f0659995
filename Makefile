# The two entry points of the study. Both create .venv from environment.txt when it is missing
# or older than environment.txt, so a fresh clone needs nothing else.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
PROFILE ?= quick
# One torch/BLAS thread per process: on 2 cores, more threads only contend (REFERENCE.md).
export OMP_NUM_THREADS ?= 1
export MKL_NUM_THREADS ?= 1

.PHONY: reproduce test test-slow venv clean-venv

venv: $(STAMP)

$(STAMP): environment.txt pyproject.toml
	test -x $(VPY) || $(PY) -m venv $(VENV)
	$(VPY) -m pip install --quiet -r environment.txt
	$(VPY) -m pip install --quiet --no-deps --no-build-isolation -e .
	$(VPY) -m ipykernel install --sys-prefix --name python3 --display-name "Python 3 (laser .venv)" >/dev/null
	touch $(STAMP)

# Main job on the default profile. Until the experiment notebooks exist this runs what exists:
# the task-suite throughput measurement that every later budget is planned from.
reproduce: $(STAMP)
	$(VPY) -m laser_lib.envs --measure --out results/envs/throughput.csv

# Default test tier: everything not marked slow.
test: $(STAMP)
	$(VPY) -m pytest -q

test-slow: $(STAMP)
	$(VPY) -m pytest -q -m slow

clean-venv:
	rm -rf $(VENV)
