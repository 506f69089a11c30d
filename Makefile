# Two entry points for a fresh machine: `make demo` and `make test`. Both create .venv first.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo demo-crowd train-bundled snapshot-bundled test venv bench extension clean

# requirements-ray.txt is the optional Ray extra (the `ray` sampling backend and Ray crowds):
# the tests install it to cover that backend; nothing else needs it.
$(STAMP): requirements.txt requirements-ray.txt
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "needs $(PYTHON) (Blender 4.2-5.0 and bpy 5.0.1 use Python 3.11)"; exit 1; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt -r requirements-ray.txt
	touch $(STAMP)

venv: $(STAMP)

# The whole pipeline headless: import a clip, train a few minutes, bake with arrows, save
# demo_out/demo.blend and its preview PNGs, print the metrics (rfc_blender/batch.py demo).
demo: $(STAMP)
	$(PY) rfc_blender/batch.py demo --minutes 3 --out demo_out

# A crowd of 20 characters x 30 s from the synthesizer that ships in models/cmu_locomotion (no
# training): demo_out/crowd_filmstrip.png and demo_out/crowd.blend (rfc_blender/batch.py demo-crowd).
demo-crowd: $(STAMP)
	$(PY) rfc_blender/batch.py demo-crowd --count 20 --seconds 30 --out demo_out

# Continue training the bundled synthesizer in the background (restores its live job folders
# from models/cmu_locomotion when missing), and copy its state back into the repository
# (models/cmu_locomotion/README.md).
train-bundled: $(STAMP)
	PY=$(abspath $(PY)) models/cmu_locomotion/train.sh start

snapshot-bundled: $(STAMP)
	PY=$(abspath $(PY)) models/cmu_locomotion/train.sh snapshot

test: $(STAMP)
	$(PY) -m pytest -q tests

# The bpy tests (tests/test_blender_*.py) on the oldest and newest LTS the add-on supports,
# with the bpy module of Blender 4.2 and 4.5; `make test` covers 5.0 (bpy 5.0.1). Not part of
# `make test` (two more venvs and two more runs of the bpy tests, about a minute each once the
# venvs exist). The venvs live outside the repo (COMPAT_DIR/bpy42, COMPAT_DIR/bpy45) and are
# made if missing, pinned; pytest runs from .venv, the bpy scripts with RFC_BPY_PYTHON set to
# the venv's Python. bpy 4.2's wheel leaves numpy unpinned: numpy 1.26.4, as 4.5 and 5.0 pin.
COMPAT_DIR ?= /tmp
BPY_COMPAT := 42 45
BPY_VERSION_42 := 4.2.23
BPY_VERSION_45 := 4.5.15
COMPAT_PINS := numpy==1.26.4 mujoco==3.3.7 torch==2.13.0 pytest==8.3.4

.PHONY: test-compat

$(COMPAT_DIR)/bpy%/.installed:
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "needs $(PYTHON)"; exit 1; }
	test -x $(COMPAT_DIR)/bpy$*/bin/python || $(PYTHON) -m venv $(COMPAT_DIR)/bpy$*
	$(COMPAT_DIR)/bpy$*/bin/python -m pip install --quiet --upgrade pip
	$(COMPAT_DIR)/bpy$*/bin/python -m pip install --quiet bpy==$(BPY_VERSION_$*) $(COMPAT_PINS)
	touch $@

test-compat: $(STAMP) $(foreach v,$(BPY_COMPAT),$(COMPAT_DIR)/bpy$(v)/.installed)
	status=0; for v in $(BPY_COMPAT); do \
	  echo "== bpy tests with $$($(COMPAT_DIR)/bpy$$v/bin/python -m pip show bpy | grep ^Version)"; \
	  RFC_BPY_PYTHON=$(COMPAT_DIR)/bpy$$v/bin/python $(PY) -m pytest -q tests/test_blender_*.py || status=1; \
	done; exit $$status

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
