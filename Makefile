# The two entry points of the README: `make demo` and `make test`.
# Each creates .venv if it is missing and installs graspkb into it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.graspkb-installed
DEMO_CLOUD := datasets/data/samples/mug_partial.ply
OUT := out

.PHONY: demo test lint install clean

$(STAMP): setup.cfg pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,dev]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/graspkb query $(DEMO_CLOUD) --task pick_lift --top 5 --json $(OUT)/grasps.json --plot $(OUT)/grasps.png
	$(BIN)/graspkb execute $(DEMO_CLOUD) --grasps $(OUT)/grasps.json --attempts 5 --record $(OUT)/demo.gif --json $(OUT)/result.json

test: $(STAMP)
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) $(OUT) build *.egg-info
