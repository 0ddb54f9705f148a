# aalrt front door. `make run` and `make test` set up .venv themselves.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: run test unit nbtest lab uitest lint notebooks bench clean venv

$(STAMP): pyproject.toml constraints.txt
	@echo "setting up $(VENV) (first time, or after pyproject.toml / constraints.txt changed)"
	@test -x $(PY) || { echo "  [1/4] creating the virtual environment"; $(PYTHON) -m venv $(VENV); }
	@echo "  [2/4] upgrading pip"
	@$(PY) -m pip install --quiet --upgrade pip
	@echo "  [3/4] installing aalrt and its pinned dependencies (a few minutes: about 130 packages)"
	@$(PY) -m pip install --quiet -c constraints.txt -e ".[dev]"
	@echo "  [4/4] registering the aalrt Jupyter kernel"
	@$(PY) -m ipykernel install --sys-prefix --name aalrt --display-name "Python (aalrt)" >/dev/null
	@touch $(STAMP)
	@echo "$(VENV) ready"

venv: $(STAMP)

# `make run ARGS="--line FILE [--vehicle FILE]"` runs another line into results/<line id>/.
# Inside the conda environment of environment.yml (`conda activate aalrt`) `make run` uses
# that environment's python and Jupyter kernel instead of creating .venv.
ifeq ($(CONDA_DEFAULT_ENV),aalrt)
run:
	python -m aalrt.workbook.batch $(ARGS)
else
run: $(STAMP)
	$(PY) -m aalrt.workbook.batch $(ARGS)
endif

test: $(STAMP)
	$(PY) -m pytest tests
	@if ls notebooks/*.ipynb >/dev/null 2>&1; then \
	  $(PY) -m pytest --nbval notebooks --nbval-kernel-name aalrt --nbval-sanitize-with tests/nbval_sanitize.cfg -p no:cacheprovider; \
	fi

unit: $(STAMP)
	$(PY) -m pytest tests

# Containers run as root, where Jupyter refuses to start without --allow-root.
ALLOW_ROOT := $(if $(filter 0,$(shell id -u)),--allow-root,)

lab: $(STAMP)
	$(VENV)/bin/jupyter lab notebooks $(ALLOW_ROOT)

# Real-browser test of every notebook with sliders (JupyterLab + headless Debian chromium);
# screenshots in results/ui/. Needs /usr/bin/chromium (apt-get install chromium).
uitest: $(STAMP)
	$(PY) -m pytest tests/ui --ui -p no:cacheprovider -v -s

lint: $(STAMP)
	$(VENV)/bin/ruff check aalrt tests benchmarks

notebooks: $(STAMP)
	$(PY) -m aalrt.workbook.notebooks

# mealpy pins numpy<=1.26, so the library comparison runs in its own venv (.venv-bench)
# and never changes the versions the tests and notebooks are pinned to.
BENCH_PY := .venv-bench/bin/python

$(BENCH_PY): pyproject.toml
	test -x $(BENCH_PY) || $(PYTHON) -m venv .venv-bench
	$(BENCH_PY) -m pip install --quiet -e ".[bench]" || $(BENCH_PY) -m pip install --quiet -e .
	touch $(BENCH_PY)

bench: $(STAMP) $(BENCH_PY)
	mkdir -p results
	$(PY) benchmarks/braking.py
	$(PY) benchmarks/driving.py
	$(PY) benchmarks/accuracy.py --nlp-budget 300 --max-intervals 3200
	$(PY) benchmarks/supply.py
	$(PY) benchmarks/clothoid.py
	$(PY) benchmarks/band.py
	$(PY) benchmarks/service_day.py
	$(BENCH_PY) benchmarks/optimisers.py

clean:
	rm -rf results .pytest_cache .venv-bench
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
