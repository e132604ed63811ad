# granfluid — build, test, benchmark.
#
#   make test        unit + physics tests in an optimised test profile (a few minutes on 2 cores)
#   make test-long   the long physics checks (marked #[ignore]), tens of minutes
#   make bench       engine throughput table (median of 3 runs per point, one thread)
#   make test-slurm  the job-array path on a real single-node Slurm (installs Debian's slurm, as root)
#   make campaign    the default campaign end to end: run → reduce → tables (results/default/)

CARGO ?= cargo
PROFILE_TEST := --profile test-opt
# The release binary (honours CARGO_TARGET_DIR, which CI points at a build cache).
BIN := $(or $(CARGO_TARGET_DIR),target)/release/granfluid
export GRANFLUID_BIN := $(abspath $(BIN))

.PHONY: build test test-long test-slurm bench lint campaign

build:
	$(CARGO) build --release

test:
	$(CARGO) test --workspace --all-targets $(PROFILE_TEST)

test-long:
	$(CARGO) test --workspace $(PROFILE_TEST) -- --ignored

test-slurm: build
	bash tests/slurm/test-slurm.sh

lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets $(PROFILE_TEST) -- -D warnings

bench: build
	$(BIN) bench --repeats 3 --large

campaign: build
	$(BIN) campaign run campaigns/default.toml
	$(BIN) campaign tables campaigns/default.toml
	@echo "tables: results/default/tables/scalars.md"
