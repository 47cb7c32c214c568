# Search targets; the top-level Makefile defines VENV and $(VENV)/.installed
# and includes this file.
LOCOMAN ?= $(VENV)/bin/locoman
CLUSTER_DB ?= locoman.db
CLUSTER_LISTEN ?= tcp/127.0.0.1:7447
CLUSTER_WORKERS ?= $(shell nproc 2>/dev/null || echo 2)
SCENARIO ?= scenario1

.PHONY: cluster-local run table2

## cluster-local: coordinator + one worker per core in the foreground; Ctrl-C stops all.
## No sleep between the two: workers retry connecting (with backoff) until the coordinator
## listens, and give up (non-zero exit) only after --connect-timeout.
cluster-local: $(VENV)/.installed
	@trap 'kill -TERM $$workers $$coord 2>/dev/null; wait' INT TERM; \
	$(LOCOMAN) coordinator --db $(CLUSTER_DB) --listen $(CLUSTER_LISTEN) & coord=$$!; \
	$(LOCOMAN) worker --count $(CLUSTER_WORKERS) --connect $(CLUSTER_LISTEN) & workers=$$!; \
	echo "cluster-local: coordinator + $(CLUSTER_WORKERS) workers; in another shell:"; \
	echo "  $(LOCOMAN) submit $(SCENARIO) --wait --db $(CLUSTER_DB)"; \
	wait

## run: the main job, a scenario 1 search end to end (embedded coordinator + workers);
## first the compiled kinematic NLP (locoman compile: gcc ~3 min once, ~1 s when cached)
run: $(VENV)/.installed
	$(LOCOMAN) compile $(SCENARIO)
	$(LOCOMAN) run $(SCENARIO) --db $(CLUSTER_DB)

## table2: the paper's Table II reproduced (bench/bench_table2.py: seeded searches per
## scenario, mean ± std next to the paper's values); e.g. TABLE2_ARGS="--seeds 5"
TABLE2_ARGS ?=
table2: $(VENV)/.installed
	$(BIN)/python bench/bench_table2.py $(TABLE2_ARGS)

## zoo: every shipped scene but the paper's two, searched with its default rules and a
## time budget (bench/bench_zoo.py); e.g. ZOO_ARGS="--budget 300 --order statics"
ZOO_ARGS ?=
.PHONY: zoo
zoo: $(VENV)/.installed
	$(BIN)/python bench/bench_zoo.py $(ZOO_ARGS)
