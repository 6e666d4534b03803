# `make demo` / `make test` / `make bench` create .venv on first use and install the package
# editable, with the test extra.  pyproject.toml maps models/ and diagrams/ into the package
# (handover_drake.models, handover_drake.diagrams), so an editable install and a wheel find them alike.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.installed
# Meshcat may serve on localhost; any remote fetch (e.g. Drake's remote drake_models package) fails fast.
ENV     = DRAKE_ALLOW_NETWORK=meshcat MPLBACKEND=Agg
# Drake allocates at every plant step; on jemalloc (Debian: apt install libjemalloc2) the hand-over
# takes ~16 % less wall time, with identical results.  Preloaded when installed; JEMALLOC= turns it off.
JEMALLOC ?= $(firstword $(wildcard /usr/lib/*/libjemalloc.so.2))
ifneq ($(JEMALLOC),)
ENV    += LD_PRELOAD=$(JEMALLOC)
endif
OUT    ?= out

.PHONY: demo test bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	$(ENV) $(BIN)/handover-drake compile
	touch $(STAMP)

demo: $(STAMP)
	mkdir -p $(OUT)
	$(ENV) $(BIN)/handover-drake demo --out $(OUT)

test: $(STAMP)
	$(ENV) $(BIN)/python -m pytest -q

bench: $(STAMP)
	$(ENV) $(BIN)/handover-drake bench all

# Numba's caches of the compiled kernels (handover_drake/kernel_mode.py) go with the venv.
clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
	find handover_drake \( -name '*.nbi' -o -name '*.nbc' \) -delete
