# The README's quick start is the first two targets.
VENV := .venv
BIN := $(VENV)/bin

.PHONY: help demo test test-full cluster cluster-venv rl rl-venv compare lint layers type format bench bench-all results-pybullet clean docs

help:  ## list the targets
	@grep -E '^[a-z-]+:.*##' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  %-10s %s\n", $$1, $$2}'

demo:  ## plain install, then reproduce the paper's Section 3 (writes results/paper/)
	python3 -m venv .venv && .venv/bin/pip install . && .venv/bin/hnav reproduce

test:  ## editable install with the dev extra, then the whole test suite but the slow marks
	python3 -m venv .venv && .venv/bin/pip install -e ".[dev,bullet]" && .venv/bin/pytest -m "not slow"

test-full:  ## every test, paper-scale ones included
	$(BIN)/pytest

# hydra-ray-launcher pins cloudpickle<3, so the launchers get a venv of their own;
# HNAV_REQUIRE_CLUSTER=1 turns a missing launcher's skip into a failure
cluster:  ## the Ray and submitit-local sweeps of docs/sweeps.md, in a venv of their own (.venv-cluster)
	test -x .venv-cluster/bin/pytest || $(MAKE) cluster-venv
	HNAV_REQUIRE_CLUSTER=1 .venv-cluster/bin/pytest -n 0 -m cluster -rs tests/app/test_cluster.py

cluster-venv:  ## just make .venv-cluster (CI makes it while the main tests run)
	python3 -m venv .venv-cluster && .venv-cluster/bin/pip install -q --no-compile -e ".[ray,slurm,test]"

rl:  ## the RL rows: SB3's checker, its VecEnvs, PPO/SAC training and the RL leaderboard smoke, in .venv-rl
	test -x .venv-rl/bin/pytest || $(MAKE) rl-venv
	HNAV_REQUIRE_RL=1 .venv-rl/bin/pytest -n 0 -m rl -rs tests/leaderboard/test_rl.py

rl-venv:  ## just make .venv-rl: PyTorch's CPU build first (2.13.0 here), then the rl extra
	python3 -m venv .venv-rl && .venv-rl/bin/pip install -q --no-compile torch==2.13.0 && .venv-rl/bin/pip install -q --no-compile -e ".[rl,test]"

compare:  ## the whole leaderboard (results/compare), RL included: needs .venv-rl
	test -x .venv-rl/bin/hnav || $(MAKE) rl-venv
	.venv-rl/bin/hnav compare

type:  ## mypy strict on hybridnav/
	$(BIN)/mypy

lint:  ## ruff check and format check, and the import-linter layers
	$(BIN)/ruff check . && $(BIN)/ruff format --check . && $(BIN)/lint-imports

layers:  ## the import-linter contracts of pyproject.toml: layers, no cycle, private modules
	$(BIN)/lint-imports

format:  ## apply ruff's fixes and formatting
	$(BIN)/ruff check --fix . && $(BIN)/ruff format .

bench:  ## the quick benchmarks, into results/benchmarks/ (then: python docs/blocks.py)
	for b in bench_kinematic bench_planner bench_cli bench_world_load; do \
	  $(BIN)/python benchmarks/$$b.py --out results/benchmarks/$$b.jsonl || exit 1; done

bench-all: bench  ## every benchmark (about 20 minutes), into results/benchmarks/
	for b in bench_ekm bench_navigation bench_sweep ekm_departures bench_reproduce; do \
	  $(BIN)/python benchmarks/$$b.py --out results/benchmarks/$$b.jsonl || exit 1; done
	$(BIN)/python benchmarks/bench_bullet.py --parity --out results/benchmarks/bench_bullet.jsonl

results-pybullet:  ## the pybullet transfer and scenario results, into results/pybullet/ (about 30 minutes)
	$(BIN)/python benchmarks/pybullet_results.py

docs:  ## build the documentation site into site/ (mkdocs build --strict), installing mkdocs if missing
	$(BIN)/python -c "import material, mkdocstrings_handlers.python" 2>/dev/null || $(BIN)/pip install -q "mkdocs-material>=9.5" "mkdocstrings[python]>=0.26"
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

clean:  ## remove the venvs, caches and results (but the committed paper, benchmarks, pybullet)
	rm -rf $(VENV) .venv-cluster .venv-rl .pytest_cache .ruff_cache build dist
	find results -mindepth 1 -maxdepth 1 ! -name paper ! -name benchmarks ! -name pybullet ! -name navigation ! -name compare -exec rm -rf {} + 2>/dev/null || true
