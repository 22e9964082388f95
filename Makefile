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
	test -f sessions/demo/session.toml || $(VENV)/bin/boresight simulate sessions/demo --preset paper --seed 1
	$(VENV)/bin/boresight solve sessions/demo --json reports/demo/result.json
	$(VENV)/bin/boresight report sessions/demo --out reports/demo

test: $(STAMP)
	$(PY) -m pytest

bench: $(STAMP)
	$(PY) benchmarks/run_all.py

clean:
	rm -rf $(VENV) sessions/demo reports/demo
