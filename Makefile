# Two commands do everything on a fresh machine:
#   make demo   virtual environment + extension build + the main job on the default scene
#   make test   the same set-up, then cargo test and pytest
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed

.PHONY: demo test bench bench-full reproduce reproduce-quick build venv lint fmt clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(VPY) -m pip install --quiet --upgrade pip
	$(VPY) -m pip install --quiet -r requirements-dev.txt
	touch $(STAMP)

venv: $(STAMP)

build: $(STAMP)
	VIRTUAL_ENV=$(abspath $(VENV)) PATH=$(abspath $(VENV))/bin:$$PATH \
	    $(VENV)/bin/maturin develop --release --quiet

demo: build
	$(VENV)/bin/hevc-otpa demo

test: build
	cargo test --release --quiet
	$(VPY) -m pytest -q

# Benchmarks: criterion (Rust) and the package's own comparison suites.
bench: build
	cargo bench --bench edt --bench clearance --bench search --bench hevc --bench hybrid_astar -- --quick
	$(VPY) -m pytest benches -q --benchmark-enable --benchmark-only
	$(VENV)/bin/hevc-otpa bench all
	$(VPY) benches/bench_retime.py
	$(VPY) benches/bench_pipeline.py --variants 20 --out bench_out
	$(VPY) benches/bench_baselines.py --queries 20 --out bench_out
	$(VPY) benches/success_rate.py --quick --out bench_out/success_rate

# The full success-rate table of BENCHMARKS.md (200 episodes per cell, ~12 min on 2 cores).
bench-full: build
	$(VPY) benches/success_rate.py --trials 200 --jobs 2 --out bench_out/success_rate

# The paper's Tables 1-3 for all five methods (hevc_otpa.reproduction): Dask LocalCluster,
# one worker per core, resumable; writes reproduce_out/report.md, report.html, results.parquet.
reproduce: build
	$(VENV)/bin/hevc-otpa reproduce --out reproduce_out

reproduce-quick: build
	$(VENV)/bin/hevc-otpa reproduce --quick --out reproduce_out/quick

lint:
	cargo fmt --all -- --check
	cargo clippy --all-targets --release -- -D warnings
	$(VENV)/bin/ruff check python tests benches

fmt:
	cargo fmt --all
	$(VENV)/bin/ruff check --fix python tests benches
	$(VENV)/bin/ruff format python tests benches

clean:
	rm -rf target $(VENV) hevc_otpa_demo
