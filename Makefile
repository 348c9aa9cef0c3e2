# Two commands do everything on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: setup test test-lowest demo bench docs clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[all,test,bench,docs]"
	touch $(STAMP)

# One BLAS thread per process: two pytest workers on two cores, and the same floating-point
# paths (hence the same seeded numbers) on every run.
test: setup
	$(PY) -m ruff check .
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 $(PY) -m pytest -n 2 --durations=20 tests

# The quick part of the suite with every dependency at the lower bound that pyproject.toml
# states (tools/lowest_pins.py): how those bounds are kept true. Downloads ~400 MB once.
test-lowest:
	$(PYTHON) -m venv .venv-lowest
	$(PYTHON) tools/lowest_pins.py > .venv-lowest/pins.txt
	.venv-lowest/bin/python -m pip install --quiet --only-binary=:all: -r .venv-lowest/pins.txt
	.venv-lowest/bin/python -m pip install --quiet --no-deps -e .
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 .venv-lowest/bin/python -m pytest -n 2 -m "not slow" tests

# The putting study and the microscope calibration on bundled synthetic data, each ending with its
# report: demo-output/putting.html|.pdf and demo-output/calibration.html|.pdf. Each prints one line
# per step and a short summary table; `make demo QUICK=1` runs the same steps on less data.
# The two parts share nothing, so they run side by side, one core each (measured: the quick parts
# take 32 s and 22 s of CPU, one after the other 54 s): puttstat's lines show as its steps end,
# microcal's (kept in demo-output/calibration-demo.txt) are printed when both are done.
DEMO_FLAGS := $(if $(QUICK),--quick,)
DEMO_REPORTS := demo-output/putting.html demo-output/putting.pdf demo-output/calibration.html demo-output/calibration.pdf

demo: setup
	mkdir -p demo-output
	@OPENBLAS_NUM_THREADS=1 $(VENV)/bin/microcal demo -o demo-output/calibration $(DEMO_FLAGS) \
	    > demo-output/calibration-demo.txt 2>&1 & calibration=$$!; \
	OPENBLAS_NUM_THREADS=1 $(VENV)/bin/puttstat demo -o demo-output/putting $(DEMO_FLAGS); putting=$$?; \
	wait $$calibration; status=$$?; echo; cat demo-output/calibration-demo.txt; \
	test $$putting -eq 0 && test $$status -eq 0
	@echo; echo "Reports:"; for f in $(DEMO_REPORTS); do echo "  $$f"; done

bench: setup
	$(PY) benchmarks/run_all.py

clean:
	rm -rf $(VENV) .venv-lowest demo-output bench-output
