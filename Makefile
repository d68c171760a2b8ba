# dlc entry points. `make demo` runs the main job on the embedded synthetic default,
# `make test` runs the test suite. Both set up .venv first when needed.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.setup-stamp
SYSLIBS := libusb-1.0-0 libgl1 libgomp1
THREADS ?= 2

.PHONY: setup syslibs demo test lint format bench clean-venv

setup: $(STAMP)

# Re-run the install only when the package metadata or the native sources changed.
$(STAMP): pyproject.toml CMakeLists.txt $(wildcard native/*/*.cpp native/*/*.hpp)
	@$(MAKE) --no-print-directory syslibs
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip >/dev/null
	$(PY) -m pip install -e ".[dev,bench]"
	@touch $(STAMP)

# open3d needs a few shared libraries; install the missing ones when we are root.
syslibs:
	@missing=""; for p in $(SYSLIBS); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = "0" ] && command -v apt-get >/dev/null; then \
	    echo "installing system libraries for open3d:$$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; \
	  else \
	    echo "open3d needs the system libraries:$$missing"; \
	    echo "install them (e.g. sudo apt-get install$$missing) and re-run make setup"; exit 1; \
	  fi; \
	fi

demo: setup
	OMP_NUM_THREADS=$(THREADS) $(PY) scripts/demo.py

test: setup
	$(VENV)/bin/lint-imports --no-cache
	OMP_NUM_THREADS=$(THREADS) $(PY) -m pytest -q tests --nbmake notebooks

lint: setup
	$(VENV)/bin/lint-imports --no-cache
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

format: setup
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

bench: setup
	$(PY) scripts/bench_sim.py

clean-venv:
	rm -rf $(VENV)
