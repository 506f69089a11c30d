# Two entry points for a fresh machine: `make demo` and `make test`. Both create .venv first.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test venv bench extension clean

$(STAMP): requirements.txt
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "needs $(PYTHON) (Blender 4.2-5.0 and bpy 5.0.1 use Python 3.11)"; exit 1; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt
	touch $(STAMP)

venv: $(STAMP)

# The whole pipeline headless: import a clip, train a few minutes, bake with arrows, save
# demo_out/demo.blend and its preview PNGs, print the metrics (rfc_blender/batch.py demo).
demo: $(STAMP)
	$(PY) rfc_blender/batch.py demo --minutes 3 --out demo_out

test: $(STAMP)
	$(PY) -m pytest -q tests

bench: $(STAMP)
	for f in bench/bench_*.py; do $(PY) $$f || exit 1; done

# The installable extension zip, built by Blender's own extension CLI (the one behind
# `blender --command extension build`), run from the bpy wheel with Blender's tag list.
BL_SCRIPTS = $(firstword $(wildcard $(VENV)/lib/python3*/site-packages/bpy/*/scripts))
BL_EXT = $(PY) $(BL_SCRIPTS)/addons_core/bl_pkg/cli/blender_ext.py
BL_TAGS = --valid-tags $(BL_SCRIPTS)/modules/_bpy_internal/extensions/tags.py

extension: $(STAMP)
	$(BL_EXT) validate $(BL_TAGS) .
	mkdir -p dist
	$(BL_EXT) build $(BL_TAGS) --source-dir . --output-dir dist

clean:
	rm -rf build dist .pytest_cache
