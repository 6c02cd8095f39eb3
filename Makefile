# Each target creates .venv and installs the project (with the solver and dev extras) when that
# has not happened yet or pyproject.toml changed, so on a fresh clone one command is enough.
# EXTRAS=scip,dev leaves out the commercial solvers' free editions, Bonmin, Ipopt and SHOT
# (casadi, shotpy), CHOLMOD (cvxopt, GPL-3: SuperLU then serves) and Dask (their tests then
# skip).
PYTHON ?= python3
EXTRAS ?= solvers,minlp,fast,dask,dev
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: bytecode test test-slow export bench bench-smoke bench-full bench-energy bench-greedy bench-sizes bench-export bench-scip bench-scip-input bench-solvers bench-polish bench-editions bench-scale bench-certify bench-bounds bench-lns bench-points bench-variability search-best bench-multistart bench-collection lint library clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --upgrade pip
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-compile -e '.[$(EXTRAS)]'
	-$(BIN)/python -m compileall -q -j 0 $(VENV)/lib >/dev/null
	touch $(STAMP)

# Bytecode of everything installed (above) and of the project's own packages, compiled on
# every core (pip compiles one file at a time). Where PYTHONDONTWRITEBYTECODE is set in the
# environment (as on the machine this was measured on), no process writes bytecode, so what
# is not compiled beforehand is compiled again in every test worker and every command the
# tests start. A file that does not compile is left to the interpreter, which says why when
# it is imported.
bytecode: $(STAMP)
	-$(BIN)/python -m compileall -q -j 0 bendbench runners models instances >/dev/null

lint: $(STAMP)
	$(BIN)/ruff check .

# The tests run on TEST_JOBS processes (pytest-xdist; each idle worker takes the next test).
TEST_JOBS ?= 2

test: lint bytecode
	$(BIN)/python -m pytest -q -n $(TEST_JOBS) --dist worksteal

test-slow: bytecode
	$(BIN)/python -m pytest -q -n $(TEST_JOBS) --dist worksteal -m slow

# The benchmark: the default suite (10-20 minutes on 2 cores), records, tables and plots in
# results/ (summary.md, cells.csv, methods.csv, best.json, *.png).
bench: $(STAMP)
	$(BIN)/bendbench bench --suite default --jobs 2 --out results

bench-smoke: $(STAMP)
	$(BIN)/bendbench bench --suite smoke --jobs 2 --out results/smoke

bench-full: $(STAMP)
	$(BIN)/bendbench bench --suite full --jobs 2 --out results/full

# The model collection for solvers elsewhere (every variant of every instance of the default
# suite, gzipped, written by the vectorised builder on two processes, with manifest.csv and
# collection.solu; resumable); see docs/collection.md.
export: $(STAMP)
	$(BIN)/bendbench export-collection --suite default --builder arrays --jobs 2 --gzip --quiet --resume -o collection

# Reference values of that collection, MIPLIB's way: HiGHS (MILP, convex QP), SCIP (every
# class) and the free editions of COPT, CPLEX, Gurobi and Xpress where a model fits (their
# classes) solve each model up to 16x16 from its own file on one thread within 5000 nodes
# (deterministic; a 30 s wall-clock cap, which the answers flag when it ends a solve), every
# point checked and re-scored; the larger models keep the export's values (the shipped best
# points and the proven bounds); collection.solu, manifest.csv and the answers' table then
# go to results/collection. The project's own lift search (the instance of each exact
# miqp_gauge model, under either stroke rule) then runs with 100000 nodes a search and a
# 300 s cap; the twins carry its proofs to the other exact models.
# Resumable: an answer whose model file and limits are unchanged is kept once its point
# checks again.
bench-collection: export
	$(BIN)/bendbench bench-collection collection --nodes 5000 --seconds 30 --max-free-pixels 256 --jobs 2 --quiet
	$(BIN)/bendbench bench-collection collection --solvers lift --nodes 100000 --seconds 300 --max-free-pixels 256 --jobs 2 --quiet
	mkdir -p results/collection
	cp collection/manifest.csv collection/collection.solu collection/bench/answers.csv results/collection/

# Micro-benchmarks of the building blocks.
bench-energy: $(STAMP)
	$(BIN)/python benchmarks/energy.py --out results/energy_timing.md

bench-greedy: $(STAMP)
	$(BIN)/python benchmarks/greedy_update.py --sizes 32 64 --radii 8 16 24 --repeats 3 --out results/greedy_update.md

# The README's tables (the 128x128 models take most of an hour to build and write 3 times).
bench-sizes: $(STAMP)
	$(BIN)/python benchmarks/model_sizes.py --sizes 16 64 128 --repeats 3 --out results/model_sizes.md
	$(BIN)/python benchmarks/map_sizes.py --instance mixed-64-s1 --out results/map_sizes.md

# The collection's gzip levels, its export of one 64x64 grid, every variant, by the vectorised
# builder on one and two processes and through Pyomo on two, then of the whole default suite
# (about 15 minutes on 2 cores).
bench-export: $(STAMP)
	$(BIN)/python benchmarks/gzip_levels.py --out results/gzip_levels.md
	$(BIN)/python benchmarks/export_speed.py --instance mixed-64-s1 --runs arrays:1:3 arrays:2:3 pyomo:2:1 --out results/export_speed.md
	$(BIN)/python benchmarks/export_speed.py --suite default --runs arrays:2:1 --out results/export_suite.md

bench-polish: $(STAMP)
	$(BIN)/python benchmarks/polish.py --sizes 16 64 256 512 --repeats 3 --highs-up-to 64 --lbfgs-up-to 256 --out results/polish_methods.md

bench-scip: $(STAMP)
	$(BIN)/python benchmarks/scip_convexity.py --repeats 3 --time-limit 30 --out results/scip_convexity.md

# SCIP's inputs (arrays in process, the .nl file) and the .nl file's two forms side by side,
# and the 4x4 instances with its default options (about 20 minutes).
bench-scip-input: $(STAMP)
	$(BIN)/python benchmarks/scip_input.py --out results/scip_input.md

# Which solver ran on what and proved what, from make bench's records, with Ipopt and HiGHS on
# the polish QP (run make bench first).
bench-solvers: $(STAMP)
	$(BIN)/python benchmarks/solvers.py --records-from results --out results/solvers.md

# Real size: Pyomo against the vectorised builder, greedy / smooth_complex / polish on 32..512
# grids and every real sketch in instances/sketches (about 1.5 hours on one core).
bench-scale: $(STAMP)
	$(BIN)/python benchmarks/scale.py --sizes 32 64 128 256 512 --repeats 3 --greedy-limit 1200 --out results/scale.md

# Certified optima and what hull McCormick and tight jumps buy: the certify-small suite (4x4
# and 5x5, 105 cells of at most 10 minutes, about 2 hours on one core), then results/certify.md
# and the merged results/best.json. The certify suite (8x8 and 16x16, up to 8.5 hours) is best
# run on a cluster: bendbench bench --suite certify --scheduler ADDRESS --out results/certify.
bench-certify: $(STAMP)
	$(BIN)/bendbench bench --suite instances/suites/certify-small.json --jobs 1 --quiet --no-plots --out results/certify-small
	$(BIN)/bendbench bench --suite certify-gauge --solvers cplex --jobs 1 --quiet --no-plots --out results/certify-gauge
	$(BIN)/bendbench bench --suite certify-gauge --solvers scip --jobs 1 --quiet --no-plots --out results/certify-gauge-scip
	$(BIN)/python benchmarks/certify.py --out results/certify.md

# Proven lower bounds (bendbench bound, results/bounds.md): the 10x10 and 12x12 library grids as
# one exact block each (certified optima; arcs, spiral and crossing at 12x12 do not fit CPLEX's
# free edition and get SCIP for 5 minutes), the fold bound, the 8x8 block bound and the two
# combined on every default-suite instance up to 32x32, the Lagrangian steps on suite
# lagrange-16 (the 16x16 grids within 3% of the target), the fold bound from 64x64 up and on bag
# l2 at full resolution beside greedy's run, and the lift search (branch and bound over face
# indices and stroke periods, no external solver) on arcs, spiral and crossing at 12x12 and the
# default suite to 16x16, 30 minutes an instance, on ellipse-32-s1 (whole and in 16x16
# blocks: where it stays below the fold bound), and with --target-ratio (R_0 searched against
# that share of the best known and no higher) on spiral-16-s1, ellipse-32-s1, arcs-32-s1 at
# w_beta 0.01 (suite lift-32) and two 64x64 grids whose B_sing lies above 0.7 of the best
# known; spiral-16-s1 once more on both cores (--jobs 2: R_0 and the singular classes at once).
# At most an hour an instance; the records' wall seconds are in results/bounds.md.
# Records in results/certify-12, results/bounds, results/sketches-full and results/lift-*;
# bounds.py merges them into results/best.json (shipping the lift search's better points), the
# report shows them.
BOUND := $(BIN)/bendbench bound --quiet --resume
LIB   := instances/library
CERTIFY_CPLEX := $(foreach f,lines mixed arcs ellipse waves spiral crossing,$(LIB)/$(f)-10-s1.json) \
	$(foreach f,lines mixed waves ellipse,$(LIB)/$(f)-12-s1.json)
CERTIFY_SCIP := $(foreach f,arcs spiral crossing,$(LIB)/$(f)-12-s1.json)
bench-bounds: $(STAMP)
	$(BOUND) $(CERTIFY_CPLEX) --block 12 --method blocks --time-limit 3600 --out results/certify-12
	$(BOUND) $(CERTIFY_SCIP) --block 12 --method blocks --time-limit 300 --out results/certify-12
	$(BOUND) --suite default --min-free-pixels 100 --max-free-pixels 256 --block 8 --method blocks --block-time 60 --time-limit 3600 --jobs 2 --out results/bounds
	$(BOUND) --suite default --min-free-pixels 257 --max-free-pixels 1024 --block 8 --method blocks --block-time 30 --time-limit 3600 --jobs 2 --out results/bounds
	$(BOUND) --suite lagrange-16 --block 8 --method lagrange --iterations 8 --block-time 60 --time-limit 3600 --jobs 2 --out results/bounds
	$(BOUND) --suite default --min-free-pixels 1025 --method fold --time-limit 3600 --out results/bounds
	$(BOUND) $(CERTIFY_SCIP) --method lift --start-dir results/best-points --time-limit 1800 --out results/lift-16
	$(BOUND) --suite default --min-free-pixels 100 --max-free-pixels 256 --method lift --start-dir results/best-points --time-limit 1800 --out results/lift-16
	$(BOUND) $(LIB)/spiral-16-s1.json --method lift --start-dir results/best-points --time-limit 3600 --out results/lift-16
	$(BOUND) $(LIB)/ellipse-32-s1.json --method lift --start-dir results/best-points --time-limit 600 --out results/lift-32
	$(BOUND) $(LIB)/ellipse-32-s1.json --method lift-blocks --block 16 --start-dir results/best-points --time-limit 1200 --out results/lift-32
	$(BOUND) $(LIB)/spiral-16-s1.json --method lift --target-ratio 0.905 --start-dir results/best-points --time-limit 3600 --out results/lift-16
	$(BOUND) $(LIB)/ellipse-32-s1.json --method lift --target-ratio 0.801 --start-dir results/best-points --time-limit 3600 --out results/lift-32
	$(BOUND) --suite lift-32 --method lift --target-ratio 0.97 --start-dir results/best-points --time-limit 3600 --out results/lift-32
	$(BOUND) $(LIB)/ellipse-64-s1.json $(LIB)/spiral-64-disc-n0.05-s2.json --method lift --target-ratio 0.701 --start-dir results/best-points --time-limit 3600 --out results/lift-64
	$(BOUND) $(LIB)/spiral-16-s1.json --method lift --target-ratio 0.905 --jobs 2 --start-dir results/best-points --time-limit 3600 --out results/lift-16
	$(BOUND) $(LIB)/ellipse-64-s1.json $(LIB)/spiral-64-disc-n0.05-s2.json --method lift --coarse 2 --target-ratio 0.72 --start-dir results/best-points --time-limit 2400 --out results/lift-64
	$(BOUND) $(LIB)/spiral-64-s1.json --method lift --coarse 2 --target-ratio 0.72 --jobs 2 --start-dir results/best-points --time-limit 3000 --out results/lift-64
	$(BOUND) $(LIB)/spiral-32-s1.json --method lift --coarse 2 --target-ratio 0.8 --jobs 2 --start-dir results/best-points --time-limit 1800 --out results/lift-32
	$(BOUND) --suite instances/suites/lift-32-wb.json --method lift --coarse 2 --target-ratio 0.8 --start-dir results/best-points --time-limit 1800 --out results/lift-32
	$(BOUND) $(LIB)/spiral-32-s1.json --method lift --coarse 2 --coarse-classes 2 --target-ratio 0.8 --start-dir results/best-points --time-limit 1800 --out results/lift-32
	$(BOUND) $(LIB)/spiral-16-s1.json --method lift --coarse-classes 2 --target-ratio 0.905 --start-dir results/best-points --time-limit 3600 --out results/lift-16
	$(BOUND) --suite instances/suites/lift-32-wb.json --method lift --coarse 2 --coarse-classes 2 --target-ratio 0.8 --start-dir results/best-points --time-limit 1800 --out results/lift-32
	$(BOUND) --suite instances/suites/lift-32-wb1.json --method lift --coarse 2 --coarse-classes 2 --target-ratio 0.8 --jobs 2 --start-dir results/best-points --time-limit 1200 --out results/lift-32
	$(BIN)/bendbench bench --suite sketches-full --jobs 2 --quiet --no-site --resume --out results/sketches-full
	$(BOUND) --suite sketches-full --method fold --time-limit 3600 --out results/sketches-full
	$(BOUND) --suite instances/suites/sketches-full.json --method lift --coarse 2 --target-ratio 0.91 --start-dir results/best-points --time-limit 1800 --out results/sketches-full
	$(BIN)/python benchmarks/lift_gains.py --time-limit 600 --out results/lift_gains.md
	$(BIN)/python benchmarks/coarse_bounds.py --part-time 30 --out results/coarse_bounds.md
	$(BIN)/python benchmarks/bounds.py --out results/bounds.md
	$(BIN)/bendbench report --out results

# LNS against greedy at 1, 3 and 10 times greedy's time (16x16 and 32x32; the README gives the
# commands of the other tables: 64, 128, 256, the certified instances and the sketches).
bench-lns: $(STAMP)
	$(BIN)/python benchmarks/lns.py --min-size 16 --max-size 32 --out results/lns.md

# The best point of every instance of results/best.json in results/best-points/: the methods
# that found the points no record here holds run again (same limits, at most 15 minutes a cell),
# then the report ships every point that re-scores to its instance's best E_angle.
bench-variability: $(STAMP)
	$(BIN)/python benchmarks/variability.py --out results/variability --md results/variability.md --jobs 2

bench-points: $(STAMP)
	$(BIN)/python benchmarks/best_points.py --results results --jobs 2
	$(BIN)/bendbench report --out results
	$(BIN)/python benchmarks/best_points.py --results results --jobs 2 --rerun-bounds
	$(BIN)/bendbench report --out results

# Every best-known value searched again: on every instance of results/best.json one cell of
# lns whose start is the multistart search for half of its limit (20 s up to 12x12, 120 s up
# to 32x32, 360 s up to 64x64, 1200 s above; 2.4 hours of cells, resumable), merged into
# results/best.json by the report; results/search.md lists the seconds and what moved.
search-best: $(STAMP)
	$(BIN)/python benchmarks/search_best.py --results results --jobs 2
	$(BIN)/bendbench report --out results
	$(BIN)/python benchmarks/search_best.py --table --results results --out results/search.md

# The multistart baseline over seeds 0-4 beside corner, 10 s a cell on the default suite's
# instances (about 20 minutes on 2 jobs): results/multistart.md.
bench-multistart: $(STAMP)
	$(BIN)/python benchmarks/multistart.py --out results/multistart --md results/multistart.md --jobs 2

bench-editions: $(STAMP)
	$(BIN)/python benchmarks/edition_limits.py --out results/edition_limits.md

library: $(STAMP)
	$(BIN)/bendbench library

clean:
	rm -rf $(VENV) build *.egg-info
