# Two entry points for a fresh machine: `make demo` and `make test`.
VENV := .venv
BIN := $(VENV)/bin

.PHONY: install demo test lint bench clean

$(VENV)/.installed: pyproject.toml constraints.txt scripts/setup.sh
	bash scripts/setup.sh

install: $(VENV)/.installed

demo: install
	$(BIN)/hybrid demo --out out/demo

test: install
	bash scripts/install_chromium.sh
	$(BIN)/ruff check hybrid segmentation mrf rules estimator_base tests benchmarks
	$(BIN)/python -m pytest -n 2 --durations=15 tests

lint: install
	$(BIN)/ruff check hybrid segmentation mrf rules estimator_base tests benchmarks

bench: install
	for script in benchmarks/bench_*.py; do $(BIN)/python $$script || exit 1; done

clean:
	rm -rf $(VENV) out .pytest_cache
