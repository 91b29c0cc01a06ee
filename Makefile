# One command sets everything up and runs the main job (`make run`); one sets up and runs the
# tests (`make test`). Both create .venv, install torch==2.13.0 (CPU) first, then every other
# dependency at the versions and hashes of requirements/dev.lock (`make lock` rewrites it from
# pyproject.toml), then the project itself.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-$(shell cat pyproject.toml requirements/dev.lock | sha1sum | cut -c1-10)
DATA   ?= data/sim-highway
MODEL  ?= models/highway/model.pt
HTTP_PORT ?= 8000
GRPC_PORT ?= 50051

.PHONY: setup lock run serve test clean checkpoint-highway checkpoint-highway-us101 checkpoint-urban checkpoint-urban-lankershim checkpoint-highway-ngsim experiment-ngsim

setup: $(STAMP)

$(STAMP): pyproject.toml requirements/dev.lock
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q torch==2.13.0
	$(BIN)/python -m pip install -q --require-hashes --no-deps -r requirements/dev.lock
	$(BIN)/python -m pip install -q --no-deps -e .
	$(BIN)/python -m pip check
	rm -f $(VENV)/.installed-*
	touch $@

# The locks: every dependency but torch (installed first, from the CPU wheel) pinned with its
# hashes; serve.lock is the container's (the core dependencies), dev.lock the checkout's.
# torch resolves to the CPU wheel (its dependencies, not CUDA's, go in the locks): from the
# local wheel folder where there is one, else from PyTorch's CPU index.
TORCH_WHEELS ?= /opt/wheels
TORCH_SOURCE = $(if $(wildcard $(TORCH_WHEELS)),--find-links $(TORCH_WHEELS),\
  --extra-index-url https://download.pytorch.org/whl/cpu --index-strategy unsafe-best-match)
LOCK_ARGS = --generate-hashes --no-emit-package torch --python-version 3.11 \
  --python-platform x86_64-manylinux_2_28 $(TORCH_SOURCE) --no-header --quiet
lock:
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q uv==0.13.8
	$(BIN)/uv pip compile pyproject.toml --extra serve $(LOCK_ARGS) -o requirements/serve.lock
	$(BIN)/uv pip compile pyproject.toml --extra train --extra sim --extra dev $(LOCK_ARGS) -o requirements/dev.lock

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
	@echo "  browser: http://127.0.0.1:$(HTTP_PORT)/viz (forecast view) and http://127.0.0.1:$(HTTP_PORT)/viz/tail (tail events)"
	@echo "Stop with Ctrl-C (graceful drain)."
	$(BIN)/saml serve --model data/export/highway.onnx --http-port $(HTTP_PORT) --grpc-port $(GRPC_PORT)

# The shipped checkpoints, reproducible with one command each (each well under 2 h on 2 CPU
# cores; the step budget fixes the schedule, --max-minutes is only a safety stop). Continue an
# interrupted run with `make checkpoint-highway RESUME=--resume`. The cards score the real data
# in ../shared/data too when it is there. The highway one keeps the cognitive-set gate in range
# (csm_rho tracked; README, Training and evaluation).
RESUME ?=
NGSIM_DIR ?= ../shared/data/ngsim-us101-commonroad
LANKERSHIM_DIR ?= ../shared/data/ngsim-lankershim-commonroad
REAL_HIGHWAY = $(if $(wildcard $(NGSIM_DIR)),--real commonroad:$(NGSIM_DIR)@test)
checkpoint-highway: setup
	$(BIN)/saml simulate --profile highway --scenes 60000 --seed 0 --out data/sim-highway-60k --quiet
	$(BIN)/saml train --data sim:data/sim-highway-60k --profile highway --epochs 1000 \
	  --max-steps 3000 --max-minutes 110 --eval-every-samples 128000 --refit-mode-head 30 --seed 0 \
	  --model-config '{"csm_rho": "tracked"}' --out runs/highway --quiet $(RESUME)
	mkdir -p models/highway && cp runs/highway/best.pt models/highway/model.pt
	$(BIN)/python -m model.training.card --checkpoint models/highway/model.pt --data sim:data/sim-highway-60k \
	  --summary runs/highway/train_summary.json --datacard data/sim-highway-60k/datacard.json \
	  --command "make checkpoint-highway" $(REAL_HIGHWAY)

# The same recipe on the traffic fitted to NGSIM US-101 groups 1-14 and observed through a
# sensor model (docs/results/sim_to_real/README.md), with the constant-velocity prior (better on
# NGSIM than the acceleration prior here), scored on the unseen groups 15-20. The shipped model
# trained on highway-us101-ou, the preset before its tracker fixes: from the tracker-observed
# preset this recipe transfers worse after 3 000 steps (NGSIM groups 13-14 RMSE_5s 1.37 x CV
# against 1.07 x), and better after 1 000 steps but with a classifier that ranks one mode first
# in 99.9 % of the windows (docs/results/sim_to_real/README.md), so neither replaced it.
checkpoint-highway-us101: setup
	$(BIN)/saml simulate --preset highway-us101-ou --scenes 60000 --seed 0 --out data/sim-us101-sensor-60k --quiet
	$(BIN)/saml train --data sim:data/sim-us101-sensor-60k --profile highway --epochs 1000 \
	  --max-steps 3000 --max-minutes 110 --eval-every-samples 128000 --refit-mode-head 30 --seed 0 \
	  --model-config '{"kinematic_prior": "cv"}' --out runs/highway-us101-sensor-cv --quiet $(RESUME)
	mkdir -p models/highway-us101 && cp runs/highway-us101-sensor-cv/best.pt models/highway-us101/model.pt
	$(BIN)/python -m model.training.card --checkpoint models/highway-us101/model.pt --data sim:data/sim-us101-sensor-60k \
	  --summary runs/highway-us101-sensor-cv/train_summary.json --datacard data/sim-us101-sensor-60k/datacard.json \
	  --command "make checkpoint-highway-us101" $(REAL_HIGHWAY)

checkpoint-urban: setup
	$(BIN)/saml simulate --profile urban --scenes 16000 --seed 0 --out data/sim-urban-16k --workers 1 --quiet
	OMP_NUM_THREADS=1 $(BIN)/saml train --data sim:data/sim-urban-16k --profile urban --epochs 1000 \
	  --max-steps 8000 --max-minutes 110 --eval-every-samples 32000 --refit-mode-head 30 --seed 0 \
	  --out runs/urban --quiet $(RESUME)
	mkdir -p models/urban && cp runs/urban/best.pt models/urban/model.pt
	$(BIN)/python -m model.training.card --checkpoint models/urban/model.pt --data sim:data/sim-urban-16k \
	  --summary runs/urban/train_summary.json --datacard data/sim-urban-16k/datacard.json \
	  --command "make checkpoint-urban" $(if $(wildcard $(LANKERSHIM_DIR)),--real commonroad:$(LANKERSHIM_DIR)@all \
	  --real 'commonroad:$(LANKERSHIM_DIR)?slices=23-26@all')

# The urban checkpoint fine-tuned on real intersections: NGSIM Lankershim split by slice (1-18
# train, 19-22 validation, 23-26 test), each (vehicle, moment) once across the copied slices;
# its card scores the sim-only models/urban beside it on the same test windows. The classifier
# also weighs the expected ADE of its choice (cls_expected_ade 3, chosen on the validation slices).
LANKERSHIM_SLICES = commonroad:$(LANKERSHIM_DIR)?split_by=slice&train=1-18&val=19-22&test=23-26
checkpoint-urban-lankershim: setup
	OMP_NUM_THREADS=1 $(BIN)/saml train --data '$(LANKERSHIM_SLICES)' --profile urban \
	  --init-from models/urban/model.pt --model-config '{"lr": 3e-4, "cls_expected_ade": 3}' --epochs 30 --batch-size 32 \
	  --refit-mode-head 30 --seed 0 --out runs/urban-lankershim --quiet $(RESUME)
	mkdir -p models/urban-lankershim && cp runs/urban-lankershim/best.pt models/urban-lankershim/model.pt
	$(BIN)/python -m model.training.card --checkpoint models/urban-lankershim/model.pt \
	  --data '$(LANKERSHIM_SLICES)' --summary runs/urban-lankershim/train_summary.json \
	  --command "make checkpoint-urban-lankershim" --compare 'sim-only models/urban=models/urban/model.pt'

# The highway checkpoint fine-tuned on every group of the real NGSIM US-101 data (for planners on
# real US highways). Its card also reports the same recipe trained on groups 1-14 only (seeds
# NGSIM_HELDOUT_SEEDS), scored on the unseen groups 15-20. The start, models/highway-ngsim/start.pt,
# is a second run of checkpoint-highway's recipe (seed 0, without the learning-curve evaluations):
# of the tracked-csm_rho runs it transferred best to the validation groups 13-14, and it fine-tunes
# better than models/highway (docs/results/ngsim_us101.md, "A start, and the KL weight, for the
# fine-tuning"). --kl-windows pooled weighs the Tail Perceiver's KL by the start's and NGSIM's
# windows together.
NGSIM_START ?= models/highway-ngsim/start.pt
NGSIM_HELDOUT_SEEDS ?= 0 1 2
NGSIM_ALL  = commonroad:$(NGSIM_DIR)?train=1-20&val=13,14&test=15-20
NGSIM_1_14 = commonroad:$(NGSIM_DIR)?train=1-14&val=13,14&test=15-20
NGSIM_TUNE = --profile highway --init-from $(NGSIM_START) --epochs 60 --batch-size 32 \
	--refit-mode-head 30 --kl-windows pooled --quiet
checkpoint-highway-ngsim: setup
	for s in $(NGSIM_HELDOUT_SEEDS); do \
	  OMP_NUM_THREADS=1 $(BIN)/saml train --data '$(NGSIM_1_14)' $(NGSIM_TUNE) --seed $$s \
	    --out runs/highway-ngsim-1-14-s$$s $(RESUME) || exit 1; done
	OMP_NUM_THREADS=1 $(BIN)/saml train --data '$(NGSIM_ALL)' $(NGSIM_TUNE) --seed 0 --out runs/highway-ngsim $(RESUME)
	mkdir -p models/highway-ngsim && cp runs/highway-ngsim/best.pt models/highway-ngsim/model.pt
	$(BIN)/python -m model.training.card --checkpoint models/highway-ngsim/model.pt --data '$(NGSIM_ALL)' \
	  --summary runs/highway-ngsim/train_summary.json --command "make checkpoint-highway-ngsim" \
	  $(foreach s,$(NGSIM_HELDOUT_SEEDS),--heldout 'runs/highway-ngsim-1-14-s$(s)/best.pt=$(NGSIM_1_14)')

# Lint first (ruff, pyproject [tool.ruff]; mypy on model/inference and service, pyproject
# [tool.mypy]), then the suite. pytest exits 5 when it collects no
# test (e.g. a -k filter matching nothing): say so, exit 0.
test: setup
	$(BIN)/ruff check model service bench load_tests tests tools
	$(BIN)/mypy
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
