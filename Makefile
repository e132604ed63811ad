# granfluid — build, test, benchmark.
#
#   make build       the portable release binary (runs on any node; kernels chosen at run time)
#   make build-native the same tuned for this processor (target-cpu=native) into target/native/
#   make test        unit + physics tests in an optimised test profile (a few minutes on 2 cores)
#   make test-long   the long physics checks (marked #[ignore]), tens of minutes
#   make bless-golden re-record the golden run summaries (tests/golden.rs) after an intended change
#   make golden-hashes every output byte of campaign, paper-quick, simulate against the recorded hashes
#   make bench       engine throughput table (median of 3 runs per point, one thread), phase sums, observation overhead
#   make test-slurm  the job-array path on a real single-node Slurm (installs Debian's slurm, as root)
#   make readme-examples   regenerate the example outputs quoted in README.md (after make campaign)
#   make campaign    the default campaign end to end: run → reduce → tables (results/default/)
#   make paper       the paper at its N and runs (campaigns/paper-*.toml): ≈ 80 min on 2 cores,
#                    resumable; figures, tables and report.md into results/paper/
#   make paper-quick the same pipeline on the quick campaigns (≈ 2 min): results/paper-quick/

CARGO ?= cargo
PROFILE_TEST := --profile test-opt
# The release binary (honours CARGO_TARGET_DIR, which CI points at a build cache).
BIN := $(or $(CARGO_TARGET_DIR),target)/release/granfluid
export GRANFLUID_BIN := $(abspath $(BIN))

.PHONY: build build-native readme-examples readme-examples-check test test-long test-slurm bench lint campaign paper paper-quick bless-golden golden-hashes

build:
	$(CARGO) build --release

# Tuned for this machine's instruction set (not portable to older nodes): target/native/.
build-native:
	RUSTFLAGS="-C target-cpu=native" $(CARGO) build --release --target-dir target/native
	@echo "native binary: target/native/release/granfluid"

test:
	$(CARGO) test --workspace --all-targets $(PROFILE_TEST)

# Re-record tests/golden/summaries.json after a change that moves trajectories on purpose
# (say in the commit which change and why).
bless-golden:
	GRANFLUID_BLESS=1 $(CARGO) test $(PROFILE_TEST) --test golden

# SHA-256 of every output of make campaign, make paper-quick and a fixed-seed simulate against
# tests/golden/outputs.sha256 (scripts/golden-hashes.sh record re-records them).
golden-hashes: build
	GRANFLUID_BIN=$(GRANFLUID_BIN) bash scripts/golden-hashes.sh check

test-long:
	$(CARGO) test --workspace $(PROFILE_TEST) -- --ignored

test-slurm: build
	bash tests/slurm/test-slurm.sh

lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets $(PROFILE_TEST) -- -D warnings

bench: build
	$(BIN) bench --repeats 3 --large
	$(BIN) bench-observe --repeats 7 --overhead

# The example outputs quoted in README.md (blocks after `<!-- example: … -->`), regenerated
# with this build; -check fails if they are stale (CI runs it after `make campaign`).
readme-examples: build
	python3 scripts/readme-examples.py
readme-examples-check: build
	python3 scripts/readme-examples.py --check

campaign: build
	$(BIN) campaign run campaigns/default.toml
	$(BIN) campaign tables campaigns/default.toml
	@echo "tables: results/default/tables/scalars.md"

# The paper (issue 6): both campaigns, their reductions and fits, then figures and report.
PAPER_SELF ?= campaigns/paper-self.toml
PAPER_COLL ?= campaigns/paper-collective.toml
# Every figure of the paper (issue 6), by the paper's label.
PAPER_FIGURES := fsqt tau msdeps08 Gaussian Dofeta superpos Fqt Clt Clomega omegamax \
	Sofom_eta005eps08q02-05 Sofom_eta005eps08q1-3 Sofom_eta02eps09q05-07 Sofom_eta02eps09q08-15 \
	DTofq nulofq soundcrossover
paper: build
	$(BIN) campaign run $(PAPER_SELF)
	$(BIN) campaign tables $(PAPER_SELF)
	$(BIN) campaign run $(PAPER_COLL)
	$(BIN) campaign tables $(PAPER_COLL)
	$(BIN) paper $(PAPER_SELF) $(PAPER_COLL) --name paper

paper-quick: build
	$(BIN) campaign run campaigns/paper-self-quick.toml
	$(BIN) campaign tables campaigns/paper-self-quick.toml
	$(BIN) campaign run campaigns/paper-collective-quick.toml
	$(BIN) campaign tables campaigns/paper-collective-quick.toml
	$(BIN) paper campaigns/paper-self-quick.toml campaigns/paper-collective-quick.toml --name paper-quick
	@for f in $(PAPER_FIGURES); do for x in png svg; do test -s results/paper-quick/figures/$$f.$$x || { echo "missing figure $$f.$$x"; exit 1; }; done; done
	@for t in qc sound transport self; do test -s results/paper-quick/tables/$$t.parquet || { echo "missing table $$t"; exit 1; }; done
	@echo "paper-quick: $(words $(PAPER_FIGURES)) figures and 4 tables in results/paper-quick/"
