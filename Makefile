# granfluid — build, test, benchmark.
#
#   make test        unit + physics tests in an optimised test profile (a few minutes on 2 cores)
#   make test-long   the long physics checks (marked #[ignore]), tens of minutes
#   make bench       engine throughput table (median of 3 runs per point, one thread)
#   make campaign    the default campaign end to end: run → reduce → tables (results/default/)

CARGO ?= cargo
PROFILE_TEST := --profile test-opt

.PHONY: build test test-long bench lint campaign

build:
	$(CARGO) build --release

test:
	$(CARGO) test --workspace $(PROFILE_TEST)

test-long:
	$(CARGO) test --workspace $(PROFILE_TEST) -- --ignored

lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets $(PROFILE_TEST) -- -D warnings

bench: build
	./target/release/granfluid bench --repeats 3 --large

campaign: build
	./target/release/granfluid campaign run campaigns/default.toml
	./target/release/granfluid campaign tables campaigns/default.toml
	@echo "tables: results/default/tables/scalars.md"
