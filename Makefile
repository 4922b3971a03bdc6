# Two commands do all the set-up: `make demo` and `make test`. `make check` is the quick tier
# for the inner loop: lint and every test but the `flight` and `slow` ones (about 3 minutes here);
# `make test` is the whole suite, as CI runs it (it lists its 25 slowest tests at the end). Both
# run on TEST_WORKERS pytest-xdist workers (below).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test check lint bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	# the Ray extra too: the suite tests the Ray backend on a local Ray
	$(BIN)/python -m pip install --quiet -e '.[test,ray]'
	# MAVProxy is a real client the tests check against. Its declared dependencies pull
	# ~1.3 GB (opencv, vtk) that --non-interactive use never imports; pyserial (in the
	# test extras) is all it needs beyond pymavlink.
	$(BIN)/python -m pip install --quiet --no-deps 'MAVProxy>=1.8.70'
	# compile the numba kernels once into their on-disk cache (~45 s on a fresh checkout)
	$(BIN)/python -m companion.warmup
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/swerve demo --out demo-out

# the suite runs on TEST_WORKERS processes (pytest-xdist; a test file stays on one worker, so
# its module fixtures run once); TEST_WORKERS=0 runs it in this process
TEST_WORKERS ?= 2

test: $(STAMP) lint
	$(BIN)/python -m pytest -q --durations=25 -n $(TEST_WORKERS) --dist loadfile

check: $(STAMP) lint
	$(BIN)/python -m pytest -q -m "not flight and not slow" -n $(TEST_WORKERS) --dist loadfile

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

bench: $(STAMP)
	$(BIN)/swerve bench nurbs
	$(BIN)/swerve bench optimizer

clean:
	rm -rf $(VENV) demo-out build *.egg-info
