# One command sets everything up and runs the main job (`make run`); one sets up and runs the
# tests (`make test`). Both create .venv, install torch==2.13.0 (CPU) first, then the project.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-$(shell cat pyproject.toml | sha1sum | cut -c1-10)
DATA   ?= data/sim-highway

.PHONY: setup run test clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q torch==2.13.0
	$(BIN)/python -m pip install -q -e '.[sim,dev]'
	rm -f $(VENV)/.installed-*
	touch $@

run: setup
	$(BIN)/saml simulate --profile highway --scenes 3000 --seed 0 --out $(DATA)
	$(BIN)/saml data stats sim:$(DATA) --json $(DATA)/stats.json
	$(BIN)/saml data plot sim:$(DATA) --index 0 --out $(DATA)/scene.png

# pytest exits 5 when it collects no test (e.g. a -k filter matching nothing): say so, exit 0.
test: setup
	@$(BIN)/python -m pytest -q tests $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest collected no tests"; exit 0; fi; exit $$rc

clean:
	rm -rf $(VENV) data .pytest_cache
