# Two entry points for users: `make run` and `make test`. Both build .venv from
# nothing but python3 and the package registries.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)

.PHONY: run test bench install clean docs docs-check notebooks

# The install step ends with `twolink warmup`: numba compiles every kernel
# once, here (a few minutes on a cold 2-core machine), so that no command
# and no lab session waits for the compiler afterwards.
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,dask]'
	$(VENV)/bin/twolink warmup
	rm -f $(VENV)/.installed-*
	touch $@

# The documentation's extra packages, on top of the test environment.
DOCS_STAMP := $(VENV)/.docs-installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)
$(DOCS_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,dask,docs]'
	rm -f $(VENV)/.docs-installed-*
	touch $@

install: $(STAMP)

# warmup again: a no-op (~0.2 s) unless the kernels changed since the install.
run: $(STAMP)
	$(VENV)/bin/twolink warmup
	$(VENV)/bin/twolink lab --fallback-demo demo

test: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m pytest -q -n 2

# The site, built from scratch (-E) into docs/_build/html with warnings as errors: a broken
# cross-reference, a bad docstring or a tutorial cell that raises fails the build.
docs: $(DOCS_STAMP)
	cd docs && ../$(PY) -m sphinx -b html -E -W --keep-going -j 2 . _build/html

# The built site in headless Chromium: figures, maths, links, screenshots in docs/_build/screenshots;
# then the browser lab (src/twolink/web) driven by scripted pointer events, timed at 1280x800.
docs-check: $(DOCS_STAMP)
	test -f docs/_build/html/index.html || $(MAKE) docs
	TWOLINK_SITE=$(CURDIR)/docs/_build/html TWOLINK_WEB=1 $(PY) -m pytest -q -p no:cacheprovider \
		tests/test_site.py tests/test_web_browser.py

# The tutorials in JupyterLab (the notebooks extra: JupyterLab and jupytext). A tutorial's .md opens
# as text on a double click; right-click it and choose Open With > Notebook (docs/tutorials/index.md).
NB_STAMP := $(VENV)/.notebooks-installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)
$(NB_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,dask,notebooks]'
	rm -f $(VENV)/.notebooks-installed-*
	touch $@

notebooks: $(NB_STAMP)
	$(VENV)/bin/jupyter lab --notebook-dir=docs/tutorials

bench: $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,dask,bench]'
	OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 \
		$(PY) benchmarks/run.py

clean:
	rm -rf $(VENV) build dist src/*.egg-info .pytest_cache .hypothesis docs/_build docs/api docs/_notebooks
