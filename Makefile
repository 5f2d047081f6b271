# All set-up on a fresh machine lives here: Debian packages, a virtual environment, the package.
#   make setup        the environment of requirements.lock (exact versions, hashes) in .venv
#   make demo         set-up, then the main job: paper-exp1 headless, its log, plots and video
#   make test         set-up, then the whole test suite (.ci/run runs exactly this)
#   make docs         set-up, then the documentation site in site/ (every warning an error)
#   make lock         resolve pyproject.toml's bounds anew into requirements.lock
#   make test-latest  the suite on the newest releases inside the bounds, in .venv-latest
#   make test-lowest  the suite on the oldest releases inside the bounds, in .venv-lowest
VENV   ?= .venv
PYTHON := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
LOCK   := requirements.lock
EXTRAS := test,snopt,dask,gym,docs
# chromium: the test that opens report.html in a headless browser
DEBIAN_PACKAGES := libosmesa6 libgl1 libegl1 chromium
# uv resolves the lock (pip-tools would too, ten times slower); pinned, so a lock made next
# year is resolved by the same rules
UV_VERSION := 0.13.15
TOOLS  := .venv-tools
BUILD_REQUIREMENT := setuptools>=77,<85
DEMO_OPTIONS ?=
# The suite runs run-demo with DEMO_OUT in a temporary folder (not over a user's renders/)
DEMO_OUT ?= renders/paper-exp1

.PHONY: setup system-packages demo run-demo test docs test-latest test-lowest lock bench lint clean

setup: system-packages $(STAMP)

system-packages:
	@missing=""; for p in $(DEBIAN_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "installing Debian packages:$$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing >/dev/null; \
	  else \
	    echo "missing Debian packages:$$missing; run: sudo apt-get install$$missing" >&2; exit 1; \
	  fi; \
	fi

# The lock holds every package of the tree, the build backend included, each with its hashes:
# nothing is resolved here, so a fresh clone gets today's environment next year too.
$(STAMP): pyproject.toml $(LOCK)
	python3 -m venv --clear $(VENV)
	$(PYTHON) -m pip install -q --no-deps --require-hashes -r $(LOCK)
	$(PYTHON) -m pip install -q --no-deps --no-build-isolation -e .
	$(PYTHON) -m pip check
	$(PYTHON) -c "from mjtrack.controllers import compiled; compiled.warm()"
	touch $(STAMP)

demo: setup
	@$(MAKE) --no-print-directory run-demo

run-demo:
	$(VENV)/bin/mjtrack run paper-exp1 --out $(DEMO_OUT) --render $(DEMO_OPTIONS)

# The suite in parallel (a worker per core, at most four): about half the wall time on two.
# loadgroup keeps a module's xdist_group (the wheel's venv, built once) on one worker.
PYTEST := -m pytest -q -n auto --maxprocesses 4 --dist loadgroup

test: setup
	$(PYTHON) $(PYTEST)

docs: setup
	NO_MKDOCS_2_WARNING=1 $(PYTHON) -m mkdocs build --strict --site-dir site

$(TOOLS)/bin/uv:
	python3 -m venv $(TOOLS)
	$(TOOLS)/bin/python -m pip install -q uv==$(UV_VERSION)

lock: $(TOOLS)/bin/uv
	echo "$(BUILD_REQUIREMENT)" | $(TOOLS)/bin/uv pip compile pyproject.toml - \
	  $(addprefix --extra ,$(subst $(comma), ,$(EXTRAS))) --python-version 3.11 \
	  --generate-hashes --no-header -o $(LOCK).new
	{ echo "# The whole dependency tree of '.[$(EXTRAS)]' for CPython 3.11 on Linux x86_64, with"; \
	  echo "# hashes; 'make setup' installs exactly this. Regenerate with 'make lock' (uv $(UV_VERSION))."; \
	  cat $(LOCK).new; } > $(LOCK)
	rm -f $(LOCK).new

# Newest (or oldest) releases inside pyproject.toml's bounds, in a venv of their own (and a
# numba cache of their own, so that the lock's kernels are not compiled again afterwards); the
# suite then tells whether a release broke something before a user finds out.
test-latest: system-packages
	python3 -m venv --clear .venv-latest
	.venv-latest/bin/python -m pip install -q --upgrade --upgrade-strategy eager -e '.[$(EXTRAS)]'
	.venv-latest/bin/python -m pip list --format=freeze > .venv-latest/versions.txt
	NUMBA_CACHE_DIR=.venv-latest/numba-cache .venv-latest/bin/python $(PYTEST)

test-lowest: system-packages $(TOOLS)/bin/uv
	echo "$(BUILD_REQUIREMENT)" | $(TOOLS)/bin/uv pip compile pyproject.toml - \
	  $(addprefix --extra ,$(subst $(comma), ,$(EXTRAS))) --python-version 3.11 \
	  --resolution lowest-direct --no-header -o .lowest.txt
	python3 -m venv --clear .venv-lowest
	.venv-lowest/bin/python -m pip install -q --no-deps -r .lowest.txt
	.venv-lowest/bin/python -m pip install -q --no-deps --no-build-isolation -e .
	.venv-lowest/bin/python -m pip check
	NUMBA_CACHE_DIR=.venv-lowest/numba-cache .venv-lowest/bin/python $(PYTEST)

comma := ,

clean:
	rm -rf $(VENV) .venv-latest .venv-lowest $(TOOLS) .lowest.txt *.egg-info site

bench: setup
	$(PYTHON) benchmarks/controllers.py
	$(PYTHON) benchmarks/simulation.py paper-exp2
	$(PYTHON) benchmarks/qp_accuracy.py
	$(PYTHON) benchmarks/render.py paper-exp1
	$(PYTHON) benchmarks/ensemble.py paper-exp2

lint: setup
	$(VENV)/bin/ruff check .
