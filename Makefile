# Every target makes or refreshes the local virtual environment itself.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: install demo test test-fast bench clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	@# setuptools prints warning banners while it builds the editable wheel: kept in a log, shown on failure
	$(PY) -m pip install --quiet -e '.[test]' >$(VENV)/install.log 2>&1 || { cat $(VENV)/install.log; exit 1; }
	$(PY) -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $@

install: $(STAMP)

demo: $(STAMP)
	test -f sessions/demo/session.toml || $(VENV)/bin/boresight simulate sessions/demo --preset paper --seed 16
	@# one solve: the report's (it writes result.json beside report.html); the table is printed from that file
	$(VENV)/bin/boresight report sessions/demo --out reports/demo
	$(PY) -m boresight.reports.result_text reports/demo/result.json

# Both cores (pytest-xdist, the test extra): each worker takes whole modules (--dist loadscope), so a module's
# fixtures are made once, the longest modules first (tests/conftest.py LONGEST_FIRST; xdist would order them by
# their number of tests); simulated sessions are shared across modules and workers (tests/conftest.py).
# make test-fast deselects the tests marked slow (end to end, Monte Carlo, emcee, notebooks, a browser): the
# edit-test loop. CI runs make test (everything). TEST_WORKERS=0 runs in this process (a debugger, -x -s).
TEST_WORKERS ?= auto
TEST_ARGS = -n $(TEST_WORKERS) $(if $(filter 0,$(TEST_WORKERS)),,--dist loadscope --no-loadscope-reorder)

test: $(STAMP)
	$(PY) -m pytest $(TEST_ARGS)

test-fast: $(STAMP)
	$(PY) -m pytest $(TEST_ARGS) -m "not slow"

bench: $(STAMP)
	$(PY) benchmarks/run_all.py

clean:
	rm -rf $(VENV) sessions/demo reports/demo

# Mutation testing (not in CI; docs/testing.md): mutmut 2 (the dev extra) over the core modules, each against
# its own fast tests, in a copy of the working tree (mutmut 2 edits the files it mutates), never this checkout.
# When mutmut 2 stops with its internal error, tools/forkmut.py runs its mutants one by one (docs/testing.md).
#   make mutate                                   # the pure math: qmethod attitude geodesy camera
#   make mutate MUTATE="error_model pipeline"     # slow: end-to-end sessions for every mutant
#   make mutate MUTATE="verdict six_dof"          # issue 24's surfaces: exports rosbag nmea identify pod posterior
#                                                 # six_dof verdict compare combine planning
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
# the surfaces of issue 24, each against its fast tests (-m "not slow": the end-to-end ones would take minutes a mutant)
FAST := -m "not slow"
mutate_src_exports := boresight/formats/exports.py
mutate_tests_exports := $(FAST) tests/test_exports.py
mutate_src_rosbag := boresight/formats/rosbag.py
mutate_tests_rosbag := $(FAST) tests/test_rosbag.py tests/test_import_axes.py tests/test_rosbag_hostile.py
mutate_src_nmea := boresight/formats/nmea.py
mutate_tests_nmea := $(FAST) tests/test_nmea.py tests/test_import_axes.py
# identify: the fast scene set: a 6-image session with look-alikes and a static lamp, the hard scene's stated
# diameter, the border reasons and the candidates cache (~10 s a surviving mutant idle)
mutate_src_identify := boresight/estimate/identify.py
mutate_tests_identify := tests/test_identify_units.py tests/test_identify_prior.py tests/test_target_diameter.py tests/test_border_disc.py \
    tests/test_solve_cache.py
mutate_src_pod := boresight/estimate/pod.py
mutate_tests_pod := $(FAST) tests/test_pod.py tests/test_mutation_guards.py
mutate_src_posterior := boresight/estimate/posterior.py
mutate_tests_posterior := tests/test_mutation_guards.py::test_posterior_intervals_are_the_gaussian_quantiles \
    tests/test_posterior.py
mutate_src_six_dof := boresight/estimate/six_dof.py
mutate_tests_six_dof := tests/test_six_dof.py::test_pose_refinement_recovers_an_exact_pose_from_a_wrong_survey \
    tests/test_mutation_guards.py::test_six_dof_prior_as_strong_as_the_data_gives_the_closed_form_map \
    tests/test_align.py::test_auto_estimates_the_position_only_with_targets_at_two_distances
mutate_src_verdict := boresight/estimate/verdict.py
mutate_tests_verdict := $(FAST) tests/test_verdict.py tests/test_mutation_guards.py
mutate_src_compare := boresight/estimate/compare.py
mutate_tests_compare := $(FAST) tests/test_compare.py tests/test_compare_pod.py tests/test_combine.py
mutate_src_combine := boresight/estimate/combine.py
mutate_tests_combine := $(FAST) tests/test_combine.py tests/test_combine_many.py
mutate_src_datum := boresight/estimate/datum_fit.py,boresight/estimate/datum.py
mutate_tests_datum := $(FAST) tests/test_datum.py tests/test_datum_coverage.py
mutate_src_deviation := boresight/estimate/deviation.py,boresight/estimate/deviation_cameras.py
mutate_tests_deviation := $(FAST) tests/test_deviation.py
mutate_src_planning := boresight/planning/single.py,boresight/planning/model.py,boresight/planning/pod.py,boresight/planning/checks.py
mutate_tests_planning := $(FAST) tests/test_planning.py tests/test_plan_pod.py tests/test_mutation_guards.py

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
