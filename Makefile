# locoman: the two README commands are `make run` (main job) and `make test` (tests).
VENV ?= .venv
PYTHON ?= python3
BIN := $(VENV)/bin

.PHONY: test lint format bench clean-cache

# Create the venv and install the project with its test and viz extras on first use.
$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test,viz]'
	touch $@

# Run the test suite; pytest's exit code 5 (no tests collected) is not a failure.
test: $(VENV)/.installed
	$(BIN)/pytest -q; rc=$$?; if [ $$rc -eq 5 ]; then echo "no tests collected"; exit 0; fi; exit $$rc

lint: $(VENV)/.installed
	$(BIN)/ruff check locoman common workers coordinator viewer tests bench
	$(BIN)/ruff format --check locoman common workers coordinator viewer tests bench

format: $(VENV)/.installed
	$(BIN)/ruff format locoman common workers coordinator viewer tests bench
	$(BIN)/ruff check --fix locoman common workers coordinator viewer tests bench

# Every benchmark but Table II (hours of searches: `make table2`).
bench: $(VENV)/.installed
	for f in bench/bench_*.py; do case $$f in *table2*) continue;; esac; $(BIN)/python $$f || exit 1; done

# Compiled CasADi functions are cached on disk (see README, "Robot model").
clean-cache:
	rm -rf $${LOCOMAN_CACHE_DIR:-$$HOME/.cache/locoman}

# The search targets (run, cluster-local) live in mk/cluster.mk once the coordinator exists.
ifneq ($(wildcard mk/cluster.mk),)
include mk/cluster.mk
else
.PHONY: run
run: $(VENV)/.installed
	$(BIN)/locoman scenario show scenario1
endif
