# One command sets everything up and runs the main job (`make run`); one sets up and runs the
# tests (`make test`). Both create .venv, install torch==2.13.0 (CPU) first, then the project.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-$(shell cat pyproject.toml | sha1sum | cut -c1-10)
DATA   ?= data/sim-highway
MODEL  ?= models/highway/model.pt
HTTP_PORT ?= 8000
GRPC_PORT ?= 50051

.PHONY: setup run serve test clean checkpoint-highway checkpoint-urban experiment-ngsim

setup: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q torch==2.13.0
	$(BIN)/python -m pip install -q -e '.[sim,dev]'
	rm -f $(VENV)/.installed-*
	touch $@

# The main job on the built-in default: simulate a small SUMO highway data set and print its
# card and statistics, export the shipped highway checkpoint to ONNX and serve it.
run: setup
	$(BIN)/saml simulate --profile highway --scenes 3000 --seed 0 --out $(DATA)
	$(BIN)/saml data stats sim:$(DATA) --json $(DATA)/stats.json
	$(BIN)/saml data plot sim:$(DATA) --index 0 --out $(DATA)/scene.png
	test -f $(MODEL) || $(MAKE) checkpoint-highway
	$(MAKE) serve

serve: setup
	$(BIN)/saml export --checkpoint $(MODEL) --format onnx --out data/export/highway.onnx
	@echo
	@echo "Starting the service (REST :$(HTTP_PORT), gRPC :$(GRPC_PORT)). In another terminal:"
	@echo "  curl -s -X POST http://127.0.0.1:$(HTTP_PORT)/predict -H 'content-type: application/json' -d @examples/predict_highway.json"
	@echo "  curl -s http://127.0.0.1:$(HTTP_PORT)/v1/model ; curl -s http://127.0.0.1:$(HTTP_PORT)/metrics | grep saml_"
	@echo "Stop with Ctrl-C (graceful drain)."
	$(BIN)/saml serve --model data/export/highway.onnx --http-port $(HTTP_PORT) --grpc-port $(GRPC_PORT)

# The shipped checkpoints, reproducible with one command each (<= 30 min on 2 CPU cores; the
# training stops at a wall-clock budget, the card records the steps it reached).
checkpoint-highway: setup
	$(BIN)/saml simulate --profile highway --scenes 20000 --seed 0 --out data/sim-highway-20k --quiet
	OMP_NUM_THREADS=1 $(BIN)/saml train --data sim:data/sim-highway-20k --profile highway --epochs 6 --max-minutes 25 --seed 0 --out runs/highway
	mkdir -p models/highway && cp runs/highway/best.pt models/highway/model.pt
	$(BIN)/python -m model.training.card --checkpoint models/highway/model.pt --data sim:data/sim-highway-20k \
	  --summary runs/highway/train_summary.json --datacard data/sim-highway-20k/datacard.json --command "make checkpoint-highway"

checkpoint-urban: setup
	$(BIN)/saml simulate --profile urban --scenes 8000 --seed 0 --out data/sim-urban-8k --workers 1 --quiet
	OMP_NUM_THREADS=1 $(BIN)/saml train --data sim:data/sim-urban-8k --profile urban --epochs 10 --max-minutes 25 --seed 0 --out runs/urban
	mkdir -p models/urban && cp runs/urban/best.pt models/urban/model.pt
	$(BIN)/python -m model.training.card --checkpoint models/urban/model.pt --data sim:data/sim-urban-8k \
	  --summary runs/urban/train_summary.json --datacard data/sim-urban-8k/datacard.json --command "make checkpoint-urban"

# pytest exits 5 when it collects no test (e.g. a -k filter matching nothing): say so, exit 0.
test: setup
	@$(BIN)/python -m pytest -q tests $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest collected no tests"; exit 0; fi; exit $$rc

# Real highway data: NGSIM US-101 in CommonRoad XML (../shared/data), groups 1-12 train, 13-14
# validation, 15-20 test; SAML fine-tuned from the simulation checkpoint (with and without the
# cognitive set) against constant velocity / acceleration on the same test windows.
NGSIM ?= commonroad:../shared/data/ngsim-us101-commonroad
experiment-ngsim: setup
	for abl in none no_csm; do OMP_NUM_THREADS=1 $(BIN)/saml train --data $(NGSIM) --profile highway \
	  --init-from $(MODEL) --ablation $$abl --epochs 15 --batch-size 32 --seed 0 --out runs/ngsim/$$abl --quiet || exit 1; \
	  $(BIN)/saml evaluate --checkpoint runs/ngsim/$$abl/best.pt --data $(NGSIM) --json runs/ngsim/$$abl.json || exit 1; \
	  $(BIN)/python -m model.training.mode_choice --checkpoint runs/ngsim/$$abl/best.pt --data $(NGSIM) \
	    --json runs/ngsim/mode_choice_$$abl.json > /dev/null || exit 1; done
	$(BIN)/saml evaluate --baseline cv --data $(NGSIM) --json runs/ngsim/cv.json
	$(BIN)/saml evaluate --baseline ca --data $(NGSIM) --json runs/ngsim/ca.json
	$(BIN)/saml evaluate --checkpoint $(MODEL) --data $(NGSIM) --json runs/ngsim/sim_only.json
	$(BIN)/python -m model.training.report "SAML (sim + NGSIM)=runs/ngsim/none.json" \
	  "SAML no_csm (sim + NGSIM)=runs/ngsim/no_csm.json" "SAML (sim only)=runs/ngsim/sim_only.json" \
	  "CV=runs/ngsim/cv.json" "CA=runs/ngsim/ca.json" --out runs/ngsim/results.md

clean:
	rm -rf $(VENV) data .pytest_cache
