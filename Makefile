# mascert — a newcomer needs only `make demo` and `make test`.
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
STAMP := $(VENV)/.installed

.PHONY: demo test bench lint docs install sysdeps clean

sysdeps:
	@bash scripts/sysdeps.sh

$(STAMP): pyproject.toml
	@$(MAKE) --no-print-directory sysdeps
	@test -x $(PY) || python3 -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet -e '.[dev,control]'
	@touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/certify example oscillators > /tmp/mascert-oscillators.toml
	$(VENV)/bin/certify run /tmp/mascert-oscillators.toml --out certify-out/oscillators; \
	  code=$$?; echo "certify run exit code: $$code (0 CERTIFIED, 1 NOT CERTIFIED, 3 INCONCLUSIVE, 4 soundness alarm)"
	$(VENV)/bin/certify check certify-out/oscillators/certificate.json
	@echo "report: $(CURDIR)/certify-out/oscillators/report.html"

test: $(STAMP)
	$(VENV)/bin/python -m pytest -q -n auto

bench: $(STAMP)
	$(VENV)/bin/python bench/bench_gain.py
	$(VENV)/bin/python bench/bench_sets.py
	$(VENV)/bin/python bench/bench_tube.py
	$(VENV)/bin/python bench/bench_states.py --large
	$(VENV)/bin/python bench/bench_network.py
	$(VENV)/bin/python bench/bench_limits.py
	$(VENV)/bin/python bench/bench_graphs.py
	$(VENV)/bin/python bench/bench_dmpc.py
	$(VENV)/bin/python bench/bench_campaigns.py
	$(VENV)/bin/python bench/bench_uncertainty.py

docs: $(STAMP)
	$(PIP) install --quiet 'sphinx>=8' 'myst-parser>=4' 'numpydoc>=1.8'
	PATH="$(CURDIR)/$(VENV)/bin:$$PATH" $(PY) scripts/screenshot.py
	$(VENV)/bin/sphinx-build -q -W --keep-going -b html docs docs/_build/html
	$(VENV)/bin/python -m pytest -q tests/test_docs.py
	@echo "docs: $(CURDIR)/docs/_build/html/index.html"

lint: $(STAMP)
	$(VENV)/bin/ruff check certify sets protocols reports tests bench
	$(VENV)/bin/mypy

clean:
	rm -rf $(VENV) certify-out .pytest_cache .mypy_cache .hypothesis docs/_build
