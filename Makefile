# The two entry points of the README: `make demo` and `make test`.
# Each creates .venv if it is missing and installs graspkb into it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.graspkb-installed
DEMO_CLOUD := datasets/data/samples/mug_partial.ply
OUT := out
# The locked versions every install uses (`make test LOCK=` installs unlocked, with the
# newest versions setup.cfg admits); `make lock` rewrites the file.
LOCK ?= constraints.txt
PIP_LOCK := $(if $(LOCK),-c $(LOCK),)

.PHONY: demo test lint typecheck install lock clean

$(STAMP): setup.cfg pyproject.toml $(LOCK)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet $(PIP_LOCK) -e '.[test,dev]'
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

# mypy on the modules listed in typecheck.txt (a list that only grows). The folders install
# as graspkb.<folder>, which mypy cannot see through the editable finder: build/typecheck
# holds a graspkb/ of links to them.
typecheck: $(STAMP)
	mkdir -p build/typecheck/graspkb
	for f in kb learning decomposition synthesis datasets; do ln -sfn ../../../$$f build/typecheck/graspkb/$$f; done
	cd build/typecheck && ../../$(BIN)/mypy $$(sed -e 's/#.*//' -e '/^ *$$/d' -e '/^-/!s/^/-m /' ../../typecheck.txt)

# A fresh venv with the newest versions setup.cfg admits, frozen into constraints.txt.
lock:
	rm -rf build/lock-venv
	$(PYTHON) -m venv build/lock-venv
	build/lock-venv/bin/python -m pip install --quiet --upgrade pip
	build/lock-venv/bin/python -m pip install --quiet -e '.[test,dev]'
	{ sed -n '/^#/p' constraints.txt; build/lock-venv/bin/python -m pip freeze --exclude-editable; } > constraints.txt.new
	mv constraints.txt.new constraints.txt
	rm -rf build/lock-venv

clean:
	rm -rf $(VENV) $(OUT) build *.egg-info
