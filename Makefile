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
