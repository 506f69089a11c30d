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

# The whole pipeline headless on the ballet clip of examples/ (CMU 05_06): import, train 3
# minutes (on, up to 7.5, while no evaluation has played the clip whole), bake the best policy
# with arrows, save demo_out/demo.blend, the filmstrip and the learning curve, and print the
# quality figures (rfc_blender/batch.py demo).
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

# Python 3.13 (Blender 5.1+ ships it) for the newest bpy module: pyenv's, else python3.13 on PATH.
PYTHON313 ?= $(or $(lastword $(sort $(wildcard $(or $(PYENV_ROOT),$(HOME)/.pyenv)/versions/3.13*/bin/python3.13))),python3.13)
export RFC_PYTHON313 := $(PYTHON313)

# The compatibility venvs live outside the repo (COMPAT_DIR/bpyXY, COMPAT_DIR/numpy2), made if
# missing, pinned. bpy 4.2 and 4.5 (LTS, Python 3.11) get the engine's pins (bpy 4.2 leaves
# numpy unpinned: 1.26.4, as 4.5 and 5.0 pin); 5.0 is .venv itself (requirements.txt). The
# newest 5.x runs Python 3.13 and bundles numpy 2: its venv has bpy, numpy 2.3.5 (the add-on's
# 3.13 pin) and mujoco, and no torch (PyPI's Linux torch is the CUDA build), so its bpy tests
# train in .venv's Python (RFC_TRAIN_PYTHON), as an animator's Blender trains in the installed
# environment. numpy2 is the engine's pins with numpy 2.3.5 (Python 3.11: the CPU torch).
COMPAT_DIR ?= /tmp
BPY_COMPAT := 42 45
BPY_VERSION_42 := 4.2.23
BPY_VERSION_45 := 4.5.15
BPY_VERSION_53 := 5.3.1
COMPAT_PINS := numpy==1.26.4 mujoco==3.3.7 torch==2.13.0 pytest==8.3.4
PINS_313 := numpy==2.3.5 mujoco==3.3.7 pytest==8.3.4
BPY53 := $(COMPAT_DIR)/bpy53/bin/python
NUMPY2 := $(COMPAT_DIR)/numpy2/bin/python
BPY_TESTS = tests/test_blender_*.py
# The add-on's pure helpers, tested without bpy.
BPY_FREE_TESTS := tests/test_blender_rig_math.py tests/test_blender_crowd_math.py tests/test_blender_bake_math.py
# The engine's tests that need neither torch nor bpy (numpy 2 under Python 3.13 in `make test`).
NO_TORCH_TESTS := tests/test_rotations.py tests/test_mocap_bvh.py tests/test_mocap_files.py \
  tests/test_mocap_malformed.py tests/test_mocap_resample.py tests/test_mocap_cross.py tests/test_humanoid.py \
  tests/test_reference.py tests/test_envs.py tests/test_kinematic_data.py tests/test_kinematic_poses.py tests/test_clipset.py \
  tests/test_foot_roll.py tests/test_steering.py tests/test_kinematic_mirror.py \
  $(BPY_FREE_TESTS)
# Three tests in those files run torch (the `core` CLI imports it; an env test samples a policy):
# they run on numpy 2 in test-numpy2, which has torch.
NEEDS_TORCH := tests/test_humanoid.py::test_cli_writes_xml_that_plain_mujoco_loads \
  tests/test_humanoid.py::test_cli_refuses_a_hand_with_a_clear_message tests/test_envs.py::test_residual_dimensions_can_explore_wider
# The suite runs in TEST_WORKERS pytest-xdist processes, a file to each (module fixtures are
# built once): most tests wait on the processes they start (Blender, workers, the CLI), so two
# on a 2-core machine overlap the waits. TEST_WORKERS=0 runs it in one process.
TEST_WORKERS ?= 2
XDIST = $(if $(filter 0,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadfile)
RUN_BPY53 = RFC_BPY_PYTHON=$(BPY53) RFC_TRAIN_PYTHON=$(abspath $(PY)) $(PY) -m pytest -q $(XDIST) $(BPY_TESTS)

.PHONY: test-compat test-numpy2

# The whole suite on .venv (bpy 5.0.1), then the bpy tests on the newest Blender (5.3.1) and
# the torch-free engine tests on its Python 3.13 with numpy 2.
test: $(STAMP) $(COMPAT_DIR)/bpy53/.installed
	$(PY) -m pytest -q $(XDIST) tests
	@echo "== bpy tests with bpy $(BPY_VERSION_53) (Python 3.13, numpy 2), training in $(PY)"
	$(RUN_BPY53)
	@echo "== engine tests without torch on Python 3.13, numpy 2"
	$(BPY53) -m pytest -q -p no:cacheprovider $(NO_TORCH_TESTS) $(addprefix --deselect ,$(NEEDS_TORCH))

$(COMPAT_DIR)/bpy%/.installed:
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "needs $(PYTHON)"; exit 1; }
	test -x $(COMPAT_DIR)/bpy$*/bin/python || $(PYTHON) -m venv $(COMPAT_DIR)/bpy$*
	$(COMPAT_DIR)/bpy$*/bin/python -m pip install --quiet --upgrade pip
	$(COMPAT_DIR)/bpy$*/bin/python -m pip install --quiet bpy==$(BPY_VERSION_$*) $(COMPAT_PINS)
	touch $@

$(COMPAT_DIR)/bpy53/.installed:
	@$(PYTHON313) -c 'import sys; assert sys.version_info[:2] == (3, 13)' 2>/dev/null || { \
	  echo "needs Python 3.13 for bpy $(BPY_VERSION_53) (pyenv install 3.13, or PYTHON313=...)"; exit 1; }
	test -x $(BPY53) || $(PYTHON313) -m venv $(COMPAT_DIR)/bpy53
	$(BPY53) -m pip install --quiet --upgrade pip
	$(BPY53) -m pip install --quiet bpy==$(BPY_VERSION_53) $(PINS_313)
	touch $@

$(COMPAT_DIR)/numpy2/.installed:
	test -x $(NUMPY2) || $(PYTHON) -m venv $(COMPAT_DIR)/numpy2
	$(NUMPY2) -m pip install --quiet --upgrade pip
	$(NUMPY2) -m pip install --quiet $(subst numpy==1.26.4,numpy==2.3.5,$(COMPAT_PINS)) -r requirements-ray.txt
	touch $@

# The engine's whole suite (all but the bpy tests) on numpy 2.3.5; `make test` runs it on 1.26.4.
# The few bpy runs inside it (batch.py) use bpy 5.3.1, which bundles numpy 2 too.
test-numpy2: $(COMPAT_DIR)/numpy2/.installed $(COMPAT_DIR)/bpy53/.installed
	RFC_BPY_PYTHON=$(BPY53) RFC_TRAIN_PYTHON=$(NUMPY2) $(NUMPY2) -m pytest -q -p no:cacheprovider \
	  $(filter-out $(wildcard $(BPY_TESTS)),$(wildcard tests/test_*.py)) $(BPY_FREE_TESTS)

# The bpy tests on every tested Blender: 4.2 and 4.5 LTS, 5.0 and the newest 5.x (about 2-3
# minutes each once the venvs exist), and the engine's suite on numpy 2. Not part of `make test`.
test-compat: $(STAMP) $(foreach v,$(BPY_COMPAT) 53,$(COMPAT_DIR)/bpy$(v)/.installed) $(COMPAT_DIR)/numpy2/.installed
	status=0; $(foreach v,$(BPY_COMPAT),echo "== bpy tests with bpy $(BPY_VERSION_$(v))"; \
	  RFC_BPY_PYTHON=$(COMPAT_DIR)/bpy$(v)/bin/python $(PY) -m pytest -q $(BPY_TESTS) || status=1;) \
	echo "== bpy tests with bpy 5.0.1 (.venv)"; $(PY) -m pytest -q $(BPY_TESTS) || status=1; \
	echo "== bpy tests with bpy $(BPY_VERSION_53) (Python 3.13), training in $(PY)"; $(RUN_BPY53) || status=1; \
	echo "== engine tests on numpy 2"; $(MAKE) --no-print-directory test-numpy2 || status=1; \
	exit $$status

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
