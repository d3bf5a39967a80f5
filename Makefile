# capscale — set-up, demo, tests, benchmarks, data and figures.
PY      ?= python3
VENV    ?= .venv
BIN     := $(VENV)/bin
# the data folder every target reads and writes
DATA    ?= data
DATA_ABS := $(abspath $(DATA))
export CAPSCALE_DATA := $(DATA_ABS)
STAMP   := $(VENV)/.installed

.PHONY: install demo test test-slow lint bench bench-plan bench-evolve bench-arclength bench-stability reach tip-resolution edge-fit data table convergence convergence-hard edge-curvature convergence-orders convergence-tip reach-table branch-ends branch-end-c05 branch-end-c05-sweep branch-end-c05-fine slack-onset slack-onset-fine tip-spectrum mesh-options quadrature startup folds folds-soft stability whole-surface compressed-rate verdict-change verdict-change-8 verdict-change-10 verdict-change-12 verdict-change-14 verdict-change-h ring-mode ring-mode-ring ring-mode-none ring-mode-orders ring-mechanism figures book clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

## demo: install into .venv, then solve and print a small default case
demo: $(STAMP)
	$(BIN)/capscale demo

## test: the fast test suite (what CI runs), one pytest-xdist worker per core
## (TEST_JOBS=1 runs it in one process); each worker keeps to one thread
TEST_JOBS ?= auto
test: $(STAMP)
	NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 \
	  $(BIN)/python -m pytest -m "not slow" -q -n $(TEST_JOBS) --dist loadscope

## test-slow: long validation runs (convergence tables, reach)
test-slow: $(STAMP)
	$(BIN)/python -m pytest -m slow -q

## lint: ruff over the package, tests and scripts (configuration in pyproject.toml)
lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks studies experiments dev

## reach: how far a branch has steady states (exploration; LAW, C, CA_MAX as make variables)
LAW ?= skalak
C ?= 1
CA_MAX ?= 3
reach: $(STAMP)
	NUMBA_NUM_THREADS=1 $(BIN)/python experiments/reach.py --law $(LAW) --C $(C) --Ca-max $(CA_MAX)

## tip-resolution: which discretisation knob resolves the pointed edges (exploration;
## STATE and RESOLUTIONS as make variables)
STATE ?= $(DATA)/states/skalak_C1/Ca_3.00000.npz
RESOLUTIONS ?= 14,1,8 14,1,12 14,2,8 18,1,12
tip-resolution: $(STAMP)
	NUMBA_NUM_THREADS=1 $(BIN)/python experiments/tip_resolution.py $(STATE) \
	    --resolutions $(RESOLUTIONS)

## edge-fit: edge curvature as a point value against a local fit (exploration; STATE, RESOLUTIONS)
edge-fit: $(STAMP)
	NUMBA_NUM_THREADS=2 $(BIN)/python experiments/edge_curvature_fit.py $(STATE) \
	    --resolutions $(RESOLUTIONS)

## bench: single-threaded benchmarks (numbers quoted in notes)
bench: $(STAMP)
	NUMBA_NUM_THREADS=1 $(BIN)/python benchmarks/bench_solver.py

## bench-plan: one quadrature plan with each closest-point routine (one core, medians, ratios)
bench-plan: $(STAMP)
	NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 $(BIN)/python benchmarks/bench_plan.py

## bench-arclength: a branch traced through its fold, secant directions against exact tangents
bench-arclength: $(STAMP)
	NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 $(BIN)/python benchmarks/bench_arclength.py

## bench-stability: the rightmost eigenvalues of one state, Davidson against ARPACK (one core)
bench-stability: $(STAMP)
	NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 $(BIN)/python benchmarks/bench_stability.py

## bench-evolve: time to a steady state from the sphere, evolve against solve (one core)
bench-evolve: $(STAMP)
	NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 $(BIN)/python benchmarks/bench_evolve.py --explicit

## data: the dataset of steady states (all branches of data/sweep.toml, the
## synthetic experiment of data/synthetic.toml and the small-deformation states;
## resumable: finished states are kept), the tables, and the studies on them: the convergence
## tables and the quadrature study resume where they stopped (states already in them are
## skipped), the others are made only if missing (remove them when the dataset changed)
data: $(STAMP)
	$(BIN)/capscale sweep data/sweep.toml --out $(DATA)/states --progress
	$(BIN)/capscale sweep data/synthetic.toml --out $(DATA)/synthetic --progress
	$(BIN)/capscale sweep data/small_deformation.toml --out $(DATA)/small --progress
	$(MAKE) table
	$(MAKE) convergence
	$(MAKE) convergence-hard
	test -f $(DATA)/edge_curvature.parquet || $(MAKE) edge-curvature
	test -f $(DATA)/convergence_orders.parquet || $(MAKE) convergence-orders
	$(MAKE) quadrature
	test -f $(DATA)/branch_ends.parquet || $(MAKE) branch-ends
	test -f $(DATA)/mesh_options.parquet || $(MAKE) mesh-options

## convergence: every state of the paper's branches in the dataset (C = 0.1, 0.5, 1, 5, NH),
## of the C <= 0 branches (C = 0, -0.25) and of the other branches on the default settings
## (C = 0.25, 0.75, 2, 3, 10)
## re-solved on a finer discretisation (order 12, tip elements of half the size, polar order 30)
## from the dataset's state, with J v's difference step bounded by the node spacing
## (fd_spacing: the finest tip meshes have nodes 1e-8 a apart); resumable (states already in
## the table are skipped: remove the table after `make data` changed the dataset)
CONV_BRANCHES := skalak_C0.1 skalak_C1 skalak_C5 neo-hookean skalak_C0 skalak_C-0.25 \
	skalak_C0.25 skalak_C0.75 skalak_C2 skalak_C3 skalak_C10
# the finer discretisation: order 12, tip elements of half the size, polar order 30 and the
# rim graded twice as far (rim_resolve 4, up to three strips; on CAPSCALE_NUMERICS=0.2, which
# has no rim strips, the first three only)
ifeq ($(CAPSCALE_NUMERICS),0.2)
CONV_FINE := auto:12,0.5,30
else
CONV_FINE := auto:12,0.5,30,rim=3,rim_resolve=4
endif
# The long ends of C = 1 and 5 (Ca >= 7), where a fine solve failed, again with the exact
# stiffness in J v (the options change the Newton path, not the state it converges to).
# C = 0.5 as its sweep solves it (data/sweep.toml): tip rings from the fitted edge curvature
# (its node value is noise where the tip goes slack, Ca >= 8.75) and the exact stiffness in
# J v; a fine state already saved (e.g. by studies/branch_end.py) is measured, not solved again
convergence: $(STAMP)
	NUMBA_NUM_THREADS=1 $(BIN)/python studies/convergence_dataset.py --branches $(CONV_BRANCHES) \
	    --fine $(CONV_FINE) --options fd_spacing=0.001 --jobs 2 --parquet $(DATA)/convergence.parquet \
	    --save-states build/convergence_states/$(notdir $(DATA))
	NUMBA_NUM_THREADS=1 $(BIN)/python studies/convergence_dataset.py --branches skalak_C1 skalak_C5 \
	    --Ca-min 7 --fine $(CONV_FINE) --options fd_spacing=0.001 exact_stiffness=1 --retry \
	    --jobs 2 --parquet $(DATA)/convergence.parquet --save-states build/convergence_states/$(notdir $(DATA))
	NUMBA_NUM_THREADS=1 $(BIN)/python studies/convergence_dataset.py --branches skalak_C0.5 \
	    --fine $(CONV_FINE),curvature=fit --label $(CONV_FINE) \
	    --options fd_spacing=0.001 exact_stiffness=1 --reuse --jobs 2 \
	    --parquet $(DATA)/convergence.parquet --save-states build/convergence_states/$(notdir $(DATA))

## convergence-hard: every state of each hard branch (C = 30 ... 1000) re-solved two orders
## higher (auto:12; auto:16 for C = 1000, which is on order 14), with tip elements of half
## the size and polar order 30, on the branches' own projection and preconditioner
## (studies/convergence_dataset.py; resumable)
HARD_SETTINGS := --options precond_extension=0 slow_newton=0.5 --label fine \
	--jobs 2 --parquet $(DATA)/convergence_hard.parquet \
	--save-states build/convergence_states/$(notdir $(DATA))
convergence-hard: $(STAMP)
	NUMBA_NUM_THREADS=1 $(BIN)/python studies/convergence_dataset.py \
	    --branches skalak_C30 skalak_C100 skalak_C300 \
	    --fine auto:12,0.5,30,projection=active-set $(HARD_SETTINGS)
	NUMBA_NUM_THREADS=1 $(BIN)/python studies/convergence_dataset.py --branches skalak_C1000 \
	    --fine auto:16,0.5,30,projection=active-set $(HARD_SETTINGS)

## edge-curvature: the two estimators of the edge curvatures (the node value at the tip's
## element corner, and the even fit over a quarter radius that numerics 0.3 reports) on the
## dataset's states and on their re-solves kept by `make convergence` and `make
## convergence-hard` in build/convergence_states/ (studies/edge_curvature.py; solves nothing)
edge-curvature: $(STAMP)
	$(BIN)/python studies/edge_curvature.py --states $(DATA)/states \
	    --fine-states build/convergence_states/$(notdir $(DATA)) \
	    --parquet $(DATA)/edge_curvature.parquet

## convergence-orders: the order of convergence on the tip policy: Skalak C = 1 at Ca 0.5, 1, 2
## at orders 8, 10 (the default), 12 and 14 (same ring rule), each from the previous order's state,
## solved to max|u| <= 1e-9 G a (at the default 1e-6 the solver's tolerance hides the changes)
convergence-orders: $(STAMP)
	NUMBA_NUM_THREADS=1 $(BIN)/python studies/convergence_study.py --C 1 --Ca 0.5 1 2 \
	    --resolutions auto:8 auto auto:12 auto:14 --from-states $(DATA)/states/skalak_C1 \
	    --tol 1e-9 --parquet $(DATA)/convergence_orders.parquet

## convergence-tip: the tip-layer policy ('auto': rings chosen from the tip curvature, order 10)
## against a finer one (order 12, tip elements of half the size, polar order 30) along the
## pointed ends of Skalak C = 5 and C = 1, each following its branch by continuation from the
## dataset's state at Ca = 3; 'auto' goes on along C = 5 to Ca = 8.5.5 (the committed run was stopped
## there for time; the branch had not failed). Not part of 'make data' (the dataset is still on
## the 14,1,8 mesh); about 2 h on one core
TIP_RUNS := "skalak 5 auto 3 3.5 4 4.5 5 5.5 6 6.5 7 7.5 8 8.5" \
            "skalak 5 auto:12,0.5,30 3 3.5 4 4.5 5" \
            "skalak 1 auto 3 3.5 4 4.5 5" \
            "skalak 1 auto:12,0.5,30 3 3.5 4 4.5 5"
convergence-tip: $(STAMP)
	rm -f $(DATA)/convergence_tip.parquet
	for e in $(TIP_RUNS); do set -- $$e; law=$$1; C=$$2; res=$$3; shift 3; \
	    NUMBA_NUM_THREADS=1 $(BIN)/python studies/tip_convergence.py --law $$law --C $$C \
	        --Ca $$@ --resolution $$res --parquet $(DATA)/convergence_tip.parquet || exit 1; done

## reach-table: the branches C = 0.5, 1 and 5 continued on the tip policy beyond the dataset's grid
## to Ca = 10 in steps of 0.5 (secant predictor), from the dataset's last state; a failure ends a
## run with its reason. Two runs at a time, one core each; hours (steps of 5-15 min past Ca = 7)
REACH_RUNS := "5 6 6.5 7 7.5 8 8.5 9 9.5 10" "1 6 6.5 7 7.5 8 8.5 9 9.5 10" \
              "0.5 5 5.5 6 6.5 7 7.5 8 8.5 9 9.5 10"
reach-table: $(STAMP)
	printf '%s\n' $(REACH_RUNS) | xargs -P 2 -I{} sh -c 'set -- {}; C=$$1; shift; \
	    NUMBA_NUM_THREADS=1 $(BIN)/python studies/tip_convergence.py --C $$C --Ca $$@ \
	        --resolution auto --parquet $(DATA)/reach_C$$C.parquet'
	$(BIN)/python -c "import glob, pandas as pd; fs = sorted(glob.glob('$(DATA)/reach_C*.parquet')); \
	    pd.concat([pd.read_parquet(f) for f in fs]).to_parquet('$(DATA)/reach.parquet', index=False)"
	rm -f $(DATA)/reach_C*.parquet

## branch-ends: where the C = -0.25 branch ends, at the dataset's resolution and a finer one
## (order 12, tip elements of half the size, polar order 30): continuation in Ca from a
## dataset state (branch, first step, minimum step, from Ca) in steps halved on every failure
## down to the minimum step; every state and the end go to data/branch_ends.parquet
## (studies/branch_end.py; about 25 min on one core). Not C = 0: from Ca = 1.125 one step on
## `auto` costs about 5 min, and its end moves with the path (see book/softer.md)
END_RUNS := "skalak_C-0.25 0.0005 1e-5 0.011"
branch-ends: $(STAMP)
	for e in $(END_RUNS); do set -- $$e; \
	    NUMBA_NUM_THREADS=1 $(BIN)/python studies/branch_end.py --branch $$1 --step $$2 \
	        --min-step $$3 --from-Ca $$4 --resolutions auto auto:12,0.5,30 \
	        --parquet $(DATA)/branch_ends.parquet || exit 1; done

## branch-end-c05: where the C = 0.5 branch ends (issue 10, item 2), at the sweep's policy and a
## finer one (order 12, tip elements of half the size, polar order 30, rim strips), with the
## sweep's solver options: from the dataset's Ca = 9 in steps of 1/32 (Ca = 9 + 1/16 fails from
## 9 on both), each step after a converged one twice as long (up to 1/8 on four rings, 1/16 on
## the finer one), none longer for two steps after a failure; one Newton solve to 1e-6 a
## step, halved on failure. 4-17 min a step on four rings, 15-45 min on the finer one, one
## core each: hours. Each state is kept in data/branch_end_states and its row in
## data/branch_ends.parquet, so a rerun goes on from the last two saved states (--resume).
## `make -j2 branch-end-c05` runs both resolutions at once.
# the solver options of the C = 0.5 branch past Ca = 8.5 (data/sweep.toml's)
C05_OPTIONS := --options fd_spacing=0.001 exact_stiffness=1
C05_END := --branch skalak_C0.5 --from-Ca 9 --previous 8.75 --step 0.03125 --grow 2 \
	--min-step 0.0078 \
	--Ca-max 10 $(C05_OPTIONS) --resume \
	--save-states $(DATA)/branch_end_states --parquet $(DATA)/branch_ends.parquet
branch-end-c05: branch-end-c05-sweep branch-end-c05-fine
branch-end-c05-sweep: $(STAMP)
	NUMBA_NUM_THREADS=1 $(BIN)/python studies/branch_end.py $(C05_END) \
	    --max-step 0.125 --resolutions auto:curvature=fit,refine_start=1
branch-end-c05-fine: $(STAMP)
	NUMBA_NUM_THREADS=1 $(BIN)/python studies/branch_end.py $(C05_END) \
	    --max-step 0.0625 --resolutions auto:12,0.5,30,rim=3,rim_resolve=4,curvature=fit

## slack-onset: C = 0.5 between Ca 8.5 (tip in tension) and 8.75 (tip slack) on the sweep's
## resolution, in steps of 1/16 and a last one of 1/32 (where the tip goes slack, for
## tip-spectrum); resumable
slack-onset: $(STAMP)
	NUMBA_NUM_THREADS=1 $(BIN)/python studies/branch_end.py --branch skalak_C0.5 --from-Ca 8.5 \
	    --previous 8 --step 0.0625 --min-step 0.0156 --Ca-max 8.71875 --resume \
	    --resolutions auto:curvature=fit,refine_start=1 $(C05_OPTIONS) \
	    --save-states $(DATA)/slack_onset_states --parquet $(DATA)/slack_onset.parquet

## slack-onset-fine: the same on the convergence study's finer discretisation (order 12, tip
## elements half as large, polar order 30, rim strips), to Ca = 8.75: the two-resolution test of
## where the tip goes slack (tests/validation/test_branch_end_states.py); 10-26 min a step
## on one core beside two other solves, resumable
C05_FINE_RES := auto:12,0.5,30,rim=3,rim_resolve=4,curvature=fit
slack-onset-fine: $(STAMP)
	NUMBA_NUM_THREADS=1 $(BIN)/python studies/branch_end.py --branch skalak_C0.5 --from-Ca 8.5 \
	    --previous 8 --step 0.0625 --min-step 0.0156 --Ca-max 8.75 --resume \
	    --resolutions $(C05_FINE_RES) $(C05_OPTIONS) \
	    --save-states $(DATA)/slack_onset_states --parquet $(DATA)/slack_onset.parquet

## tip-spectrum: the rightmost eigenvalues of the kinematic Jacobian where the C = 0.5 tip goes
## slack, on either side of it and on both resolutions, with tensed controls (C = 1 and 5), in
## three stages (dense approximation, seed, exact products: studies/tip_spectrum.py);
## resumable, 10-40 min a state on one core
C05_RINGS := $(DATA)/branch_end_states/skalak_C0.5/auto_curvature=fit,refine_start=1
C05_FINER := $(DATA)/branch_end_states/skalak_C0.5/auto_12,0.5,30,rim=3,rim_resolve=4,curvature=fit
C05_ONSET := $(DATA)/slack_onset_states/skalak_C0.5/auto_curvature=fit,refine_start=1
C05_ONSET_FINE := $(DATA)/slack_onset_states/skalak_C0.5/auto_12,0.5,30,rim=3,rim_resolve=4,curvature=fit
TIP_SPECTRUM_STATES := $(DATA)/states/skalak_C0.5/Ca_8.50000.npz $(C05_ONSET)/Ca_8.562500.npz \
	$(C05_ONSET)/Ca_8.625000.npz $(C05_ONSET)/Ca_8.687500.npz $(C05_ONSET)/Ca_8.718750.npz \
	$(DATA)/states/skalak_C0.5/Ca_8.75000.npz \
	$(C05_ONSET_FINE)/Ca_8.687500.npz $(C05_ONSET_FINE)/Ca_8.718750.npz \
	$(DATA)/states/skalak_C0.5/Ca_9.00000.npz $(C05_RINGS)/Ca_9.062500.npz $(C05_FINER)/Ca_9.062500.npz \
	$(C05_RINGS)/Ca_9.515625.npz $(C05_RINGS)/Ca_10.000000.npz $(DATA)/states/skalak_C1/Ca_8.50000.npz \
	$(DATA)/states/skalak_C5/Ca_9.00000.npz $(DATA)/states/skalak_C1/Ca_10.00000.npz
tip-spectrum: $(STAMP)
	NUMBA_NUM_THREADS=1 $(BIN)/python studies/tip_spectrum.py $(TIP_SPECTRUM_STATES) \
	    --parquet $(DATA)/tip_spectrum.parquet --vtk-dir build/tip_modes

## mesh-options: which refinement removes the error of the smooth parts (issue 10): the
## dataset's policy, order 12, and order 10 with strips graded towards the rim (1 or 2), each
## re-solved from a dataset state and compared with a reference refined in order, tip, rim and
## polar order (studies/mesh_options.py -> data/mesh_options.parquet; about 1.5 h on 2 cores)
MESH_STATES := skalak_C0.1/Ca_1.50000 skalak_C0/Ca_0.75000 neo-hookean/Ca_0.40000 \
    skalak_C0.1/Ca_2.87500 skalak_C1/Ca_6.00000
mesh-options: $(STAMP)
	NUMBA_NUM_THREADS=1 $(BIN)/python studies/mesh_options.py \
	    --states $(foreach s,$(MESH_STATES),$(DATA)/states/$(s).npz) \
	    --options auto auto:12 auto:10,rim=1 auto:10,rim=2,q_layered=40,aniso_rim=0 \
	    --reference auto:12,0.5,40,rim=2,aniso_rim=0 --jobs 2 --parquet $(DATA)/mesh_options.parquet

## quadrature: accuracy of the single-layer quadrature on the extreme states (resumable:
## the states already in the json are kept; remove it after the dataset changed)
quadrature: $(STAMP)
	NUMBA_NUM_THREADS=1 $(BIN)/python studies/quadrature_study.py --resolve q40-aniso-wide \
	    --resolve-states skalak_C5/Ca_6.00000.npz skalak_C1/Ca_6.00000.npz \
	    skalak_C0.1/Ca_2.87500.npz \
	    --json $(DATA)/quadrature.json

## startup: start-up from the rest sphere (issue 15, item 3): for each case the Newton
## solve, evolve until max|dx/dt| <= 1e-7 G a (at most 500/G) and the rightmost eigenvalues,
## on one order-6 mesh -> data/startup.parquet (one row per case) and
## data/startup_series.parquet (D(t), ...); resumable, cheapest cases first; about 40 min on one core
STARTUP_CASES := skalak:1:0.25 skalak:1:0.5 skalak:1:1 skalak:5:0.5 skalak:5:2 \
    neo-hookean:0:0.2 skalak:1:2 skalak:0.1:1 neo-hookean:0:0.4
startup: $(STAMP)
	cd studies && NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 ../$(BIN)/python startup.py \
	    --resolution 6 --cases $(STARTUP_CASES) --parquet $(DATA_ABS)/startup.parquet

## folds: where the neo-Hookean branch ends: pseudo-arclength continuation through its fold
## (issue 15, item 1) on the dataset's mesh at Ca = 0.4 (order 10, two tip rings), on the same
## mesh at order 12 and with a third ring, from the dataset's Ca = 0.35 state ->
## data/folds.parquet (+ _branch, the traced points) and data/folds/ (the state nearest each
## fold); resumable; about 50 min on one core
FOLD_MESHES := 10,1,4,1,2,0.2 12,1,4,1,2,0.2 10,1,4,1,3,0.2
folds: $(STAMP)
	cd studies && NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 ../$(BIN)/python folds.py \
	    --law neo-hookean --start-Ca 0.35 --from $(DATA_ABS)/states/neo-hookean/Ca_0.35000.npz \
	    --resolutions $(FOLD_MESHES) --ds 0.1 --parquet $(DATA_ABS)/folds.parquet --states $(DATA_ABS)/folds

## folds-soft: where the C = -0.25 branch ends (issue 15, item 1): the same continuation from the
## dataset's Ca = 0.011 state, re-solved on the dataset's policy and on the finer one of make
## branch-ends (order 12), each with the smallest singular value of J at the start and at the
## fold as a second witness, and on order 14 without it (no tip rings on any: the tip curvature
## is about 1.3), through the fold and three points round it -> rows of data/folds.parquet
## (+ _branch) and data/folds/; about 1.5 h on one core
FOLD_SOFT_MESHES := auto auto:12,0.5,30
FOLD_SOFT_CHECK := auto:14
FOLD_SOFT = cd studies && NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 ../$(BIN)/python folds.py \
	    --law skalak --C -0.25 --start-Ca 0.011 --from $(DATA_ABS)/states/skalak_C-0.25/Ca_0.01100.npz \
	    --ds 0.002 --ds-min 1e-6 --max-points 30 --after-fold 3 \
	    --parquet $(DATA_ABS)/folds.parquet --states $(DATA_ABS)/folds
folds-soft: $(STAMP)
	$(FOLD_SOFT) --resolutions $(FOLD_SOFT_MESHES) --witness dense
	$(FOLD_SOFT) --resolutions $(FOLD_SOFT_CHECK)

## table: measure the committed states into data/steady_states.parquet (with the growth
## rates of data/stability.parquet merged in when it exists)
table: $(STAMP)
	$(BIN)/capscale table $(DATA)/states --out $(DATA)/steady_states.parquet --failures $(DATA)/failures.csv \
	    $$(test -f $(DATA)/stability.parquet && echo --stability $(DATA)/stability.parquet)
	$(BIN)/capscale table $(DATA)/synthetic --out $(DATA)/synthetic.parquet
	$(BIN)/capscale table $(DATA)/small --out $(DATA)/small_deformation.parquet

## whole-surface: the check without symmetry, at low order: the rightmost eigenvalues on
## the closed surface with their symmetry classes, beside the octant's
## (studies/whole_surface.py -> data/whole_surface.parquet; about 1.5 h on one core).
## C = 0.1 at Ca = 1 has no steady state at order 4 (too coarse): that case is reported
## and skipped there.
WHOLE_CASES := skalak:1:0.05 skalak:1:1 skalak:0.1:1
whole-surface: $(STAMP)
	NUMBA_NUM_THREADS=1 $(BIN)/python studies/whole_surface.py --order 4 --cases $(WHOLE_CASES) \
	    --k 12 --parquet $(DATA)/whole_surface.parquet
	NUMBA_NUM_THREADS=1 $(BIN)/python studies/whole_surface.py --order 6 --cases $(WHOLE_CASES) \
	    --k 12 --parquet $(DATA)/whole_surface.parquet

## compressed-rate: the growth rate of a compressed bending-free state against the mesh, fixed
## orders 6-14 at C = -0.25, Ca = 0.005 and C = 1, Ca = 0.05 (studies/compressed_rate.py ->
## data/compressed_rate.parquet; about 3 min on one core)
COMPRESSED_CASES := skalak:-0.25:0.005 skalak:1:0.05
compressed-rate: $(STAMP)
	NUMBA_NUM_THREADS=1 $(BIN)/python studies/compressed_rate.py --cases $(COMPRESSED_CASES) \
	    --orders 6 8 10 12 14 --parquet $(DATA)/compressed_rate.parquet

## verdict-change: where a branch turns stable, on four meshes: C = 0.1 either side of
## tau_W^y = 0 (Ca 0.375-0.5) and C = 0 (Ca 0.54-0.6) on the dataset's tip rings and rim
## strips at polynomial orders 8, 10 (the dataset's) and 12, and C = 0.1 at order 14
## (studies/verdict_change.py -> data/verdict_change.parquet; about 6 h on one core,
## -j2 runs two orders at once); verdict-change-h: C = 0.1 at orders 8 and 10 on
## 2 x 2 elements a quarter face, those at the top point graded to a third (or half)
## the width, the tip clustered 16 (8) times: the spacing at the top apart from the order
## (about 1.5 h)
VERDICT_C01 := skalak:0.1:0.375,0.3775,0.38,0.385,0.4,0.5
VERDICT_C01_FINE := skalak:0.1:0.375,0.3775,0.38,0.385,0.4
VERDICT_C0 := skalak:0:0.54,0.55,0.56,0.565,0.6
VERDICT_C0_FINE := skalak:0:0.55,0.6
VERDICT := NUMBA_NUM_THREADS=1 $(BIN)/python studies/verdict_change.py \
    --parquet $(DATA)/verdict_change.parquet
verdict-change: verdict-change-8 verdict-change-10 verdict-change-12 verdict-change-14 \
    verdict-change-h
verdict-change-8: $(STAMP)
	$(VERDICT) --cases $(VERDICT_C01) $(VERDICT_C0) --orders 8
verdict-change-10: $(STAMP)
	$(VERDICT) --cases $(VERDICT_C01) $(VERDICT_C0) --orders 10
verdict-change-12: $(STAMP)
	$(VERDICT) --cases $(VERDICT_C01) $(VERDICT_C0_FINE) --orders 12
verdict-change-14: $(STAMP)
	$(VERDICT) --cases $(VERDICT_C01_FINE) --orders 14
verdict-change-h: $(STAMP)
	$(VERDICT) --cases $(VERDICT_C01_FINE) --orders 8 10 --mesh nsub=2,tip=16,grade=2,layers=0,rim=0
	$(VERDICT) --cases $(VERDICT_C01_FINE) --orders 8 --mesh nsub=2,tip=8,grade=1,layers=0,rim=0

## ring-mode: the hard capsule C = 300 at Ca 15-21, order 10, with the one tip ring of the
## dataset's mesh from Ca 16.5 on and without it: a growing tangential mode of the ring's
## elements at the tensed states, absent on the mesh without the ring; at Ca 19.5 also
## the ring at ratios 0.1, 0.27 and 0.35 and two rings, at Ca 21 orders 8 and 12 on the
## ring mesh (studies/verdict_change.py -> data/ring_mode.parquet; about 5.2 h on one
## core, -j2 halves it)
RING := NUMBA_NUM_THREADS=1 $(BIN)/python studies/verdict_change.py --k 4 \
    --parquet $(DATA)/ring_mode.parquet
ring-mode: ring-mode-ring ring-mode-none ring-mode-orders
ring-mode-ring: $(STAMP)
	$(RING) --cases skalak:300:19.5,21 --orders 10
	$(RING) --cases skalak:300:15 --orders 10 --mesh layers=1,ratio=0.2
	$(RING) --cases skalak:300:19.5 --orders 10 --mesh layers=1,ratio=0.35
	$(RING) --cases skalak:300:19.5 --orders 10 --mesh layers=1,ratio=0.27
	$(RING) --cases skalak:300:19.5 --orders 10 --mesh layers=1,ratio=0.1
	$(RING) --cases skalak:300:19.5 --orders 10 --mesh layers=2,ratio=0.2
ring-mode-none: $(STAMP)
	$(RING) --cases skalak:300:15,19.5,21 --orders 10 --mesh layers=0
ring-mode-orders: $(STAMP)
	$(RING) --cases skalak:300:21 --orders 8 12

## ring-mechanism: which term of J carries the ring's mode (C = 300, Ca 19.5, order 10, the
## meshes of ring-mode): the dense approximation P's spectrum, and the negative part of the
## membrane stiffness and of the single layer on each mesh, on the solver's quadrature rule
## and on a much finer one (studies/ring_mechanism.py -> data/ring_mechanism.parquet; about
## 5 min on one core)
ring-mechanism: $(STAMP)
	rm -f $(DATA)/ring_mechanism.parquet
	NUMBA_NUM_THREADS=1 $(BIN)/python studies/ring_mechanism.py --Ca 19.5 --meshes layers=0 \
	    layers=1,ratio=0.35 layers=1,ratio=0.27 layers=1,ratio=0.2 layers=1,ratio=0.1 \
	    layers=2,ratio=0.2 --parquet $(DATA)/ring_mechanism.parquet

## stability: the rightmost octant-symmetric eigenvalues of every STABILITY_EVERY-th state
## of each branch (and its last) -> data/stability.parquet (resumable), modes as VTK in
## build/modes/, then the table again with the growth rates (solver/stability.py; hours)
STABILITY_EVERY := 4
stability: $(STAMP)
	$(BIN)/capscale stability $(DATA)/states --out $(DATA)/stability.parquet --k 4 \
	    --every $(STABILITY_EVERY) --jobs 2 --vtk-dir build/modes --progress
	$(MAKE) table

## figures: every figure of the paper from the committed dataset (seconds; no solving)
figures: $(STAMP)
	$(BIN)/capscale figures --out figures

BOOK_STAMP := $(VENV)/.book-installed
$(BOOK_STAMP): pyproject.toml $(STAMP)
	$(BIN)/python -m pip install --quiet -e ".[test,book]"
	touch $(BOOK_STAMP)

MATHJAX := book/_vendor/mathjax/tex-chtml.js
$(MATHJAX):
	mkdir -p build/npm book/_vendor/mathjax
	npm install --silent --no-audit --no-fund --prefix build/npm mathjax@3
	cp -r build/npm/node_modules/mathjax/es5/* book/_vendor/mathjax/

## book: the Jupyter Book report (offline; warnings are errors) -> book/_build/html
book: $(BOOK_STAMP) $(MATHJAX)
	$(BIN)/jupyter-book build book --warningiserror --keep-going
	$(BIN)/python dev/check_book.py book/_build/html

clean:
	find . -name '*.nbi' -delete -o -name '*.nbc' -delete
	rm -rf .pytest_cache build
