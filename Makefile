# Two commands do everything on a fresh machine:
#   make demo   - create .venv, install, run `coursekeeper demo` on built-in defaults
#   make test   - create .venv, install, run the linters (make lint) and the test suite
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo lint test signalk bench mutate clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/coursekeeper demo --out out/demo

# ruff and mypy read their configuration from pyproject.toml (100 columns; files = src)
lint: $(STAMP)
	$(BIN)/ruff check src tests bench
	$(BIN)/mypy

# the suite on both cores (pytest-xdist); a test module stays on one worker (--dist loadfile),
# so its module-scoped fixtures (a sim-server, a Signal K server) start once.  Three workers on
# the two cores: the real-time helm and Signal K tests spend most of their wall time waiting
# for ship time to pass, and the third worker fills those waits (quiet machine: 4 min 34 s
# against 5 min 19 s with two)
test: $(STAMP) lint
	OPENBLAS_NUM_THREADS=1 MPLBACKEND=Agg $(BIN)/python -m pytest -n 3 --dist loadfile

# the tests against a real Signal K server alone (tests/_signalk.py: the first run installs the
# pinned signalk-server with npm into .signalk/, later runs reuse it; skipped without node/npm)
signalk: $(STAMP)
	OPENBLAS_NUM_THREADS=1 MPLBACKEND=Agg $(BIN)/python -m pytest tests/test_signalk_*.py

bench: $(STAMP)
	$(BIN)/python bench/kernel.py
	$(BIN)/python bench/single.py
	$(BIN)/python bench/batch.py
	$(BIN)/python bench/sweep.py
	$(BIN)/python bench/kb.py
	$(BIN)/python bench/helm.py
	$(BIN)/python bench/helm.py --flood
	$(BIN)/python bench/scheduling.py
	$(BIN)/python bench/track.py
	$(BIN)/python bench/gym.py
	$(BIN)/python bench/full_cases.py
	$(BIN)/python bench/signalk.py
	$(BIN)/python bench/skcontrol.py

# mutation testing of track/, helm/, autopilots/ and kb/ ([tool.mutmut] in pyproject.toml;
# docs/testing.md); not part of `make test`: hours on two cores, so niced, one child by default
# (MUTATE_CHILDREN=2 on a quiet machine).  MUTANTS= narrows it to a glob of mutant names and
# reruns every mutant it matches, e.g. make mutate MUTANTS='coursekeeper.track.*'; without it
# the run resumes: mutants with a result are skipped.  Then `mutmut results` lists the
# survivors, `mutmut show NAME` shows one
MUTATE_CHILDREN ?= 1
mutate: $(STAMP)
	set -f; OPENBLAS_NUM_THREADS=1 MPLBACKEND=Agg nice -n 15 $(BIN)/mutmut run --max-children $(MUTATE_CHILDREN) $(MUTANTS)
	@$(BIN)/mutmut results | grep -v ': not checked$$' || true
	@$(BIN)/mutmut results --all true | awk -F': ' '{ split($$1, n, "."); p = n[2]; \
	  c[p, $$2]++; t[p]++ } END { for (p in t) { k = c[p, "killed"] + c[p, "timeout"]; \
	  r = t[p] - c[p, "not checked"]; printf "%-10s %6d mutants, %6d run: %6d killed, " \
	  "%5d timeout, %5d survived, %5d no tests, %5.1f %% of those run killed\n", p, t[p], r, \
	  c[p, "killed"], c[p, "timeout"], c[p, "survived"], c[p, "no tests"], \
	  r ? 100 * k / r : 0 } }'

clean:
	rm -rf $(VENV) out mutants
