# Set-up and entry points. Every target installs what it needs first, idempotently:
# a virtual environment in .venv with the project and its pinned dependencies, and graphviz's dot.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: setup run simulate test test-fast lint bench graph clean .graphviz

setup: $(STAMP) .graphviz

# Reinstall when the project's dependencies change.
$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	@touch $(STAMP)

# graphviz's `dot` renders the system graphs (Debian package; needs root or sudo).
.graphviz:
	@command -v dot >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ]; then SUDO=; elif command -v sudo >/dev/null 2>&1; then SUDO=sudo; \
	  else echo "graphviz is missing and there is no root or sudo to install it" >&2; exit 1; fi; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq graphviz >/dev/null; }

# The main job on embedded defaults: a 3000-step match, hierarchical agent vs baseline, noise on.
run: setup
	$(BIN)/airhockey play --html replay.html --json summary.json

simulate: setup
	$(BIN)/airhockey simulate --html replay.html --summary summary.json

# The whole suite (CI: .ci/run), after the linter; the 15 slowest tests are listed at the end.
test: setup lint
	$(BIN)/python -m pytest -q --durations=15

# Every system's unit tests, without the end-to-end ones marked slow (harness episodes, training,
# matches, the soak): a few minutes.
test-fast: setup
	$(BIN)/python -m pytest -q -m "not slow"

lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

bench: setup
	$(BIN)/airhockey bench --json bench.json

graph: setup
	$(BIN)/airhockey graph --agents --out graph.svg

clean:
	rm -rf $(VENV) *.egg-info replay.html summary.json bench.json graph.svg
