# Every target makes or refreshes the local virtual environment itself.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: install demo test bench clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	$(PY) -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $@

install: $(STAMP)

demo: $(STAMP)
	test -f sessions/demo/session.toml || $(VENV)/bin/boresight simulate sessions/demo --preset paper --seed 16
	$(VENV)/bin/boresight solve sessions/demo --json reports/demo/result.json
	$(VENV)/bin/boresight report sessions/demo --out reports/demo

test: $(STAMP)
	$(PY) -m pytest

bench: $(STAMP)
	$(PY) benchmarks/run_all.py

clean:
	rm -rf $(VENV) sessions/demo reports/demo

# Mutation testing (not in CI; docs/testing.md): mutmut 2 (the dev extra) over the core modules, each against
# its own fast tests, in a copy of the working tree (mutmut 2 edits the files it mutates), never this checkout.
#   make mutate                                   # the pure math: qmethod attitude geodesy camera
#   make mutate MUTATE="error_model pipeline"     # slow: end-to-end sessions for every mutant
MUTATE ?= qmethod attitude geodesy camera
MUTATE_DIR ?= $(or $(TMPDIR),/tmp)/boresight-mutate
# mutmut 2 counts only exit code 1 as a kill: a mutant that breaks collection (pytest exit 2) would "survive"
MUTATE_PYTEST = $(abspath $(PY)) -c "import sys, pytest; sys.exit(1 if pytest.main(sys.argv[1:]) else 0)" \
    -x -q -p no:cacheprovider
mutate_src_qmethod := boresight/estimate/qmethod.py
mutate_tests_qmethod := tests/test_solve.py
mutate_src_attitude := boresight/geometry/attitude.py
mutate_tests_attitude := tests/test_attitude.py
mutate_src_geodesy := boresight/geometry/geodesy.py
mutate_tests_geodesy := tests/test_geodesy.py tests/test_geodesy_pymap3d.py
mutate_src_camera := boresight/geometry/camera.py
mutate_tests_camera := tests/test_camera_model.py
mutate_src_error_model := boresight/estimate/error_model.py
mutate_tests_error_model := tests/test_error_model.py tests/test_uncertainty.py
mutate_src_windows := boresight/estimate/windows.py
mutate_tests_windows := tests/test_windows.py
mutate_src_align := boresight/estimate/align.py
mutate_tests_align := tests/test_align.py
mutate_src_consensus := boresight/estimate/consensus.py
mutate_tests_consensus := tests/test_consensus.py
mutate_src_pipeline := boresight/estimate/windows.py,boresight/estimate/align.py,boresight/estimate/identify.py
mutate_tests_pipeline := tests/test_mountings.py tests/test_faults.py

.PHONY: mutate
mutate: $(STAMP)
	$(PY) -c 'import mutmut' 2>/dev/null || $(PY) -m pip install --quiet -e '.[dev]'
	rm -rf $(MUTATE_DIR) && mkdir -p $(MUTATE_DIR)
	git ls-files -z --cached --others --exclude-standard | tar --null --ignore-failed-read -T - -cf - | tar -xf - -C $(MUTATE_DIR)
	# no bytecode: a same-size mutant written within the second of the last one would run the stale .pyc
	cd $(MUTATE_DIR) && export PYTHONDONTWRITEBYTECODE=1 && $(foreach m,$(MUTATE),$(abspath $(PY)) -m mutmut run --paths-to-mutate '$(mutate_src_$(m))' \
	    --tests-dir tests --runner '$(MUTATE_PYTEST) $(mutate_tests_$(m))' --simple-output --no-progress; ) \
	    $(abspath $(PY)) -m mutmut results

# The package as a user gets it: a wheel built from the tracked files, installed outside the checkout, runs simulate, report and plan --report.
# The fresh venv borrows the project venv's dependencies (a .pth line, and nbconvert's templates, which pip
# would have put in the venv's share/) and installs only the wheel (--no-deps): the package's own files are
# tested without downloading the dependencies again.
WHEEL_CHECK_DIR ?= $(or $(TMPDIR),/tmp)/boresight-wheel-check
.PHONY: wheel-check
wheel-check: $(STAMP)
	rm -rf $(WHEEL_CHECK_DIR) && mkdir -p $(WHEEL_CHECK_DIR)
	git ls-files -z | tar --null -T - -cf - | (mkdir -p $(WHEEL_CHECK_DIR)/src && tar -xf - -C $(WHEEL_CHECK_DIR)/src)
	$(PY) -m pip wheel $(WHEEL_CHECK_DIR)/src --no-deps --quiet -w $(WHEEL_CHECK_DIR)/dist
	$(PY) -m venv $(WHEEL_CHECK_DIR)/venv
	$(PY) -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])' > \
	    "$$($(WHEEL_CHECK_DIR)/venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/project-deps.pth"
	mkdir -p $(WHEEL_CHECK_DIR)/venv/share/jupyter && cp -r $(VENV)/share/jupyter/nbconvert $(WHEEL_CHECK_DIR)/venv/share/jupyter/
	$(WHEEL_CHECK_DIR)/venv/bin/python -m pip install --quiet --no-deps $(WHEEL_CHECK_DIR)/dist/boresight-*.whl
	$(WHEEL_CHECK_DIR)/venv/bin/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	cd $(WHEEL_CHECK_DIR) && venv/bin/python -c 'import boresight, sys; p = boresight.__file__; \
	    sys.exit(0 if "$(CURDIR)" not in p and "site-packages" in p else f"boresight imported from {p}")'
	cd $(WHEEL_CHECK_DIR) && venv/bin/boresight simulate sessions/demo --preset paper --seed 16
	cd $(WHEEL_CHECK_DIR) && venv/bin/boresight report sessions/demo --mc 200 --posterior-steps 200 --quiet
	cd $(WHEEL_CHECK_DIR) && venv/bin/boresight plan --fov-deg 48.6 37.6 --ifov-deg 0.041 --gps-sigma-mm 3 \
	    --gps-ppm 1 --report plan >/dev/null
	test -s $(WHEEL_CHECK_DIR)/reports/demo/report.html && test -s $(WHEEL_CHECK_DIR)/plan/planning.html
	@echo "wheel-check: $$(ls $(WHEEL_CHECK_DIR)/dist/) installed outside the checkout: simulate, report, plan --report ok"
