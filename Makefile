# The two entry points of the study. Both create .venv from environment.txt when it is missing
# or older than environment.txt, so a fresh clone needs nothing else.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
PROFILE ?= quick
# Where a profile's runs go: the study's are the committed results (results/); every other profile
# has a root of its own, so that runs of different profiles never meet in one folder (a run folder
# that recorded other parameters is refused, laser_lib.sweep).
RESULTS ?= $(if $(filter study,$(PROFILE)),results,results/$(PROFILE))
# One torch/BLAS thread per process: on 2 cores, more threads only contend (REFERENCE.md).
export OMP_NUM_THREADS ?= 1
export MKL_NUM_THREADS ?= 1

EXPERIMENTS := experts offline beta_kl transfer online qualitative

.PHONY: reproduce figures throughput test test-slow venv clean-venv

venv: $(STAMP)

$(STAMP): environment.txt pyproject.toml
	@# Headless rendering (rollout clips) needs Mesa's EGL; Debian images may lack it.
	@ldconfig -p | grep -q libEGL_mesa || { command -v apt-get >/dev/null && \
	  (apt-get update -qq && apt-get install -y -qq libegl-mesa0 libgl1-mesa-dri >/dev/null) || \
	  echo "warning: Mesa EGL missing; rollout clips will fail (install libegl-mesa0)"; }
	test -x $(VPY) || $(PY) -m venv $(VENV)
	$(VPY) -m pip install --quiet -r environment.txt
	$(VPY) -m pip install --quiet --no-deps --no-build-isolation -e .
	$(VPY) -m ipykernel install --sys-prefix --name python3 --display-name "Python 3 (laser .venv)" >/dev/null
	touch $(STAMP)

# Main job: every experiment's sweep on $(PROFILE) (default quick), in dependency order, then
# the aggregation into tables and figures. Finished runs are skipped, so rerunning resumes.
reproduce: $(STAMP)
	$(VPY) -m laser_lib.sweep $(foreach e,$(EXPERIMENTS),params/$(e).yaml) --profile $(PROFILE) --results $(RESULTS)
	$(VPY) -m laser_lib.analysis --results $(RESULTS) --profile $(PROFILE)

# Tables and figures from the results already on disk (no training; minutes: docs/running.md): the study's
# (results/) by default; FIGURES_FROM=results/literal for the first study's, the literal reading
# (profile literal, its own rules: laser_lib/report_rules.py); FIGURES_FROM=results/quick for a quick
# run's. notebooks/05_figures.ipynb rebuilds them (laser_lib.analysis.build_study) and its executed
# copy, beside them, shows them.
FIGURES_FROM ?= results
FIGURES_PROFILE ?= $(if $(filter results results/,$(FIGURES_FROM)),study,$(notdir $(FIGURES_FROM)))
figures: $(STAMP)
	$(VPY) -m papermill --no-progress-bar -k python3 notebooks/05_figures.ipynb $(FIGURES_FROM)/05_figures.ipynb \
	  -p results $(abspath $(FIGURES_FROM)) -p profile $(FIGURES_PROFILE) --cwd $(FIGURES_FROM)

# Training throughput: raw MuJoCo vs stock robosuite/SB3 vs the project's path (laser_lib.bench).
throughput: $(STAMP)
	$(VPY) -m laser_lib.bench --out results/benchmarks

# Default test tier: everything not marked slow, in TEST_JOBS processes (pytest-xdist). A test file
# stays in one process (--dist loadfile): test_notebooks.py's smoke sweep of every notebook, a
# session fixture, is then built once. Measured from a fresh clone, nothing else running: 829 s of
# tests at 1 process, 470 s at 2 (263 passed; 2026-12-14).
TEST_JOBS ?= 2
test: $(STAMP)
	$(VPY) -m pytest -q -n $(TEST_JOBS) --dist loadfile

test-slow: $(STAMP)
	$(VPY) -m pytest -q -m slow

clean-venv:
	rm -rf $(VENV)
