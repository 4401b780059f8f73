# Virtual laboratory for yield loci of sphere packings — see README.md and `make help`.
# Every stage's product is a file; make rebuilds only what is missing or stale.
# Products are written as <name>.part and renamed when whole.

SHELL := /bin/bash
.DEFAULT_GOAL := help
.DELETE_ON_ERROR:

# Debian's interpreter, the one YADE is built for, in the venv tools/setup.sh makes with
# --system-site-packages for the PyPI packages apt lacks (see README "Interpreter policy").
PY := $(CURDIR)/.venv/bin/python
export PYTHONPATH := $(CURDIR)
export OMP_WAIT_POLICY := PASSIVE
export OMP_NUM_THREADS ?= 1
export MPLBACKEND := Agg
# numpy's AVX-512 loops round some results differently from its AVX2 ones in the last bit, and the
# compression's chaos turns that bit into another state: every process run here uses the loops
# an AVX2 host uses (the AVX-512 ones this CPU has are switched off; docs/reliability.md)
ifeq ($(origin NPY_DISABLE_CPU_FEATURES),undefined)
NPY_DISABLE_CPU_FEATURES := $(shell /usr/bin/python3 -c "from numpy.core._multiarray_umath import \
  __cpu_dispatch__ as D, __cpu_features__ as F; print(','.join(k for k in D if k.startswith('AVX512') and F.get(k)))" 2>/dev/null)
endif
export NPY_DISABLE_CPU_FEATURES
##   VERBOSE  1: print make's recipe lines, each phase's end, YADE's banner, the files written (default quiet)
VERBOSE ?=
export VERBOSE
# the prefix of the stage recipes: silent unless VERBOSE=1 (the stages print one line each)
Q := $(if $(filter-out 0,$(VERBOSE)),,@)

## Variables (make VAR=value):
##   P        confining (mean) pressure of the triaxial test [kPa]        (default 800)
##   N        number of spheres in the packing                            (default 2000)
##   PACKING  aniso (Powell deposition) | iso (Jodrey-Tory) | path/to/packing.h5   (default aniso)
##   SEED     random seed of the packing generator                        (default 1)
##   MODEL    contact model: hertz (Hertz-Mindlin) | linear (spring-dashpot)   (default hertz)
##            (linear ends its compression under a stress servo: docs/compress.md)
##   I        target inertial number of the shear stage                   (default 1e-3; give I=1e-5
##            for a crystal of `make crystal`, which peaks within ε_q ≈ 5e-4: docs/own-packing.md)
##   MAX_STRAIN, RECORD_STRAIN  deviatoric strain at which the shear stops without a plateau, and
##            between two records (default: the stage's, 0.3 and 1e-3; a run that has peaked and
##            keeps softening without a plateau stops earlier, saying so: docs/triaxial.md)
##   PREP     settle+compress (settle, compress, then confine and shear) | none (a PACKING=path.h5
##            confined and sheared as it is, checked first: docs/own-packing.md)   (default settle+compress)
##   PREPARATION  the prepared state (docs/preparations.md; `make states` measures them all):
##            handover (the load hand-over to 200 kPa, compressed.h5; either packing) | dense (the
##            hand-over, then frictionless to φ_bulk ≥ 0.636, fabric erased; either packing) | the
##            corners aniso-loose (= PACKING=aniso handover), aniso-dense, iso-loose, iso-dense
##            (= PACKING=iso handover) | the fabric series series-r<r> (r the lateral strain ratio:
##            -0.4 = aniso-dense, 0, 1, 3, -1); a corner or series member sets PACKING
##            (compressed-<name>.h5, triax_..._<name>.h5 beside the hand-over's) (default handover)
##   CONSOLIDATION  ramp (the wall goals geometric from the prepared p to P, 10 000 steps per decade)
##            | step (the goals set to P at once) (triax_..._step.h5; docs/preparations.md) (default ramp)
##   ROTATIONS  free | blocked (every sphere's rotations blocked: a verification aid, not physics;
##            docs/own-packing.md)                                      (default free)
##   PERIODIC refuse | walls: a PREP=none packing's periodic axes          (default refuse)
##   BOUNDARY walls (six rigid walls, the paper's) | periodic (YADE's periodic cell, no walls;
##            its own run folder <run>-periodic: docs/periodic.md)         (default walls)
##   VTK      strains at which to write VTK snapshots, e.g. VTK="0 0.01 0.05" (default none)
##   TABLE    yade-batch table for `make batch`        (default yade_scripts/tables/fig8.table)
P       ?= 800
N       ?= 2000
# a corner or series member starts from its own packing (yade_scripts/core/preparations.py: iso-* the
# Jodrey-Tory cube, every other the Powell deposit); check-params refuses another
PREPARATION ?= handover
PACKING ?= $(if $(filter iso-%,$(PREPARATION)),iso,aniso)
SEED    ?= 1
MODEL   ?= hertz
I       ?= 1e-3
MAX_STRAIN    ?=
RECORD_STRAIN ?=
PREP      ?= settle+compress
CONSOLIDATION ?= ramp
ROTATIONS ?= free
PERIODIC  ?= refuse
BOUNDARY  ?= walls
# $(call choice,NAME,allowed values): stop, naming NAME and its allowed values, unless $(NAME) is one
choice = $(if $(filter 1,$(words $(filter $($(1)),$(2)))),,$(error $(1)=$($(1)) is unknown; allowed: $(2)))
$(call choice,PREP,settle+compress none)
# the named preparations (yade_scripts/core/preparations.py; tests/test_layout.py checks the two agree)
PREPARATIONS := handover dense aniso-loose aniso-dense iso-loose iso-dense series-r-0.4 series-r0 series-r1 series-r3 series-r-1
$(call choice,PREPARATION,$(PREPARATIONS))
$(call choice,CONSOLIDATION,ramp step)
ifneq ($(PREPARATION),handover)
ifneq ($(PREP)/$(BOUNDARY),settle+compress/walls)
$(error PREPARATION=$(PREPARATION) needs PREP=settle+compress and BOUNDARY=walls (got PREP=$(PREP), BOUNDARY=$(BOUNDARY)); allowed with them: PREPARATION=handover)
endif
endif
$(call choice,ROTATIONS,free blocked)
$(call choice,PERIODIC,refuse walls)
$(call choice,BOUNDARY,walls periodic)
VTK     ?=
TABLE   ?= yade_scripts/tables/fig8.table
##   PAPER_TABLE  the campaign `make paper` runs: paper.table (the paper's conditions: four corner
##            states, linear law, fabric series, N = 8000; its cost: `make slurm DRY_RUN=1
##            TABLE=...`, docs/campaigns.md) or campaign.table (the step-confined strength
##            campaign)                                                   (default paper.table)
PAPER_TABLE ?= yade_scripts/tables/paper.table
##   BLOCK    a committed folder of paper.table's tables, docs/figures/<BLOCK>, and the lines of
##            paper.table it is made from (PAPER_LINES_<BLOCK>): paper (the four corners, block 1),
##            law (blocks 1-2), series (block 3 and the aniso-dense rows of block 1 at its
##            pressures), size (block 4 and block 1's dense pair at 100, 800, 5000 kPa, seeds 1-2);
##            `make paper-tables BLOCK=law`                               (default empty)
PAPER_BLOCKS := paper law series size
PAPER_LINES_paper  := 15-126
PAPER_LINES_law    := 15-168
PAPER_LINES_series := 22,24,26,28,50,52,54,56,78,80,82,84,169-204
PAPER_LINES_size   := 22,25,28,36,39,42,50,53,56,64,67,70,205-216
BLOCK   ?=
ifneq ($(BLOCK),)
$(call choice,BLOCK,$(PAPER_BLOCKS))
endif

# Every product path comes from yade_scripts/core/layout.py (canonical parameter values, a user's
# packing keyed by its content); RUNS is the output root.
##   RUNS     output root of every run product                            (default runs)
RUNS ?= runs
# the recipes' tools (the runner's lock, the table runner) name it in their messages
export RUNS
LAYOUT := $(shell /usr/bin/python3 -m yade_scripts.core.layout make-vars --packing "$(PACKING)" --N "$(N)" \
  --seed "$(SEED)" --model "$(MODEL)" --P-kPa "$(P)" --I "$(I)" --root "$(RUNS)" --boundary "$(BOUNDARY)" --prep "$(PREP)" \
  --rotations "$(ROTATIONS)" --preparation "$(PREPARATION)" --consolidation "$(CONSOLIDATION)" 2>/dev/null)
$(foreach v,$(LAYOUT),$(eval $(firstword $(subst =, ,$(v))) := $(patsubst $(firstword $(subst =, ,$(v)))=%,%,$(v))))

SETUP := .stamps/setup

.PHONY: help setup test test-long test-fast
help: ## list the targets and variables
	@echo "Targets:"
	@grep -hE '^[a-zA-Z0-9_.%-]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/^([^:]+):.*## (.*)/  \1\t\2/' | expand -t 22
	@echo
	@grep -hE '^##' $(MAKEFILE_LIST) | sed -E 's/^## ?//'

$(SETUP): tools/setup.sh
	@mkdir -p $(@D)
	bash tools/setup.sh
	@touch $@

setup: $(SETUP) ## install what is missing (apt: yade, python3-h5py, ...); idempotent

##   TEST_JOBS  processes `make test` runs the test files on (pytest-xdist; 1: in this process) (default 2)
TEST_JOBS ?= 2
test: $(SETUP) ## run the test suite (YADE tests included; the N >= 2000 checks of several minutes: make test-long)
	$(PY) -m pytest -q -m "not long" $(if $(filter-out 1,$(TEST_JOBS)),-n $(TEST_JOBS) --dist loadfile) tests

test-long: $(SETUP) ## run the N >= 2000 checks of several minutes (marked long; about 6 min here)
	$(PY) -m pytest -q -m long tests

test-fast: $(SETUP) ## run the tests not marked yade or slow
	$(PY) -m pytest -q -m "not yade and not slow" tests

# --- emt ---
# Effective-medium theory (emt/, docs/emt.md): Figs. 1-3, benchmark, accuracy-cost chart.
EMT_SRC      := $(wildcard emt/*.py) postprocess/figures/style.py
EMT_FIG_PDFS := figures/fig1.pdf figures/fig2.pdf figures/fig3.pdf
.PHONY: emt-figures emt-bench emt-accuracy emt-test
emt-figures: $(EMT_FIG_PDFS) ## EMT Figs. 1-3 (gamma, Delta vs p; first-yield loci) -> figures/fig{1,2,3}.{pdf,png}
$(EMT_FIG_PDFS): figures/fig%.pdf: postprocess/figures/fig%.py postprocess/figures/fig1.py $(EMT_SRC) | $(SETUP)
	$(PY) -m postprocess.figures.fig$* --out figures/fig$*
emt-bench: | $(SETUP) ## EMT timings (omega, Fig. 1-3 data, assembly path) and omega accuracy
	$(PY) benchmarks/bench_emt.py
emt-accuracy: docs/figures/emt_accuracy_cost.png ## EMT accuracy-vs-cost chart -> docs/figures/emt_accuracy_cost.png
docs/figures/emt_accuracy_cost.png: benchmarks/emt_accuracy_cost.py $(EMT_SRC) | $(SETUP)
	$(PY) benchmarks/emt_accuracy_cost.py --out docs/figures/emt_accuracy_cost
emt-test: | $(SETUP) ## EMT tests only (tests/emt, ~5 s)
	$(PY) -m pytest -q tests/emt
# --- end emt ---

# --- packings ---
# Powell deposition (aniso) and Jodrey-Tory (iso) packings, Table I, gravity settling (docs/packings.md).
# `make table1` uses N = 16000 (the paper's) unless N is given on the command line.
PACK_SRC    := postprocess/contract/measures.py postprocess/contract/h5md.py postprocess/contract/writer.py postprocess/contract/schema.py \
               postprocess/contract/sphere_box.py yade_scripts/packing/product.py
TABLE1_N    := $(if $(filter command line environment,$(origin N)),$(N),16000)
SETTLE_ARGS ?=
.PHONY: packings table1 table1-settled packing-bench settle

$(RUNS)/packings/aniso-N%-s$(CANON_SEED).h5: yade_scripts/packing/powell.py yade_scripts/packing/site_geometry.py $(PACK_SRC) | $(SETUP)
	@mkdir -p $(@D)
	$(Q)$(LOCKED) $(PY) -m yade_scripts.packing.powell --n $* --seed $(CANON_SEED) --out $@

$(RUNS)/packings/iso-N%-s$(CANON_SEED).h5: yade_scripts/packing/jodrey_tory.py $(PACK_SRC) | $(SETUP)
	@mkdir -p $(@D)
	$(Q)$(LOCKED) $(PY) -m yade_scripts.packing.jodrey_tory --n $* --seed $(CANON_SEED) --out $@

packings: $(RUNS)/packings/aniso-N$(CANON_N)-s$(CANON_SEED).h5 $(RUNS)/packings/iso-N$(CANON_N)-s$(CANON_SEED).h5 ## both packings at N, SEED

$(RUNS)/packings/table1-N$(TABLE1_N)-s$(CANON_SEED).json: $(RUNS)/packings/aniso-N$(TABLE1_N)-s$(CANON_SEED).h5 $(RUNS)/packings/iso-N$(TABLE1_N)-s$(CANON_SEED).h5 postprocess/table1.py postprocess/figures/fig_packing.py
	$(Q)$(PY) -m postprocess.table1 --aniso $(word 1,$^) --iso $(word 2,$^) --json $@ --quiet

table1: $(RUNS)/packings/table1-N$(TABLE1_N)-s$(CANON_SEED).json ## Table I: both packings (N=16000 unless N=), JSON + drawings, printed beside the paper
	@$(PY) -m postprocess.table1 --aniso $(RUNS)/packings/aniso-N$(TABLE1_N)-s$(CANON_SEED).h5 \
	  --iso $(RUNS)/packings/iso-N$(TABLE1_N)-s$(CANON_SEED).h5 --no-json
	@echo "-> $<"

table1-settled: $(RUNS)/aniso-N$(TABLE1_N)-s$(CANON_SEED)/$(MODEL)/settled.h5 postprocess/table1.py ## Table I's gravitational row on the settled packing (settles it first if needed)
	@$(PY) -m postprocess.table1 --settled $< --no-json

packing-bench: | $(SETUP) ## generation time of both packings at N = 1000, 4000, 16000 and the scaling exponent
	$(PY) benchmarks/bench_packing.py

# settled state under gravity between rigid walls (+ settled.yade.gz for the compression stage),
# one per contact model: its overlaps are an equilibrium of that model's law (a Hertz-settled
# state under linear springs holds 1000x its forces and explodes when gravity goes off).
# (a pattern rule: `make table1-settled` asks for N = 16000 while N keeps its default). The
# isotropic cube has no gravity step (Sec. III B; yade_scripts/stages/settle.py): walls only.
$(RUNS)/%/$(MODEL)/settled.h5: $(RUNS)/packings/%.h5 yade_scripts/stages/settle.py yade_scripts/scene/assemble.py | $(SETUP)
	@mkdir -p $(@D)
	$(Q)$(LOCKED) $(PY) -m yade_scripts.stages.settle --packing $< --out $@ --model $(MODEL) $(if $(filter iso-%,$*),--no-gravity) $(SETTLE_ARGS)

ifeq ($(suffix $(PACKING)),.h5)
$(MODEL_DIR)/settled.h5: $(PACKING_FILE) yade_scripts/stages/settle.py yade_scripts/scene/assemble.py | $(SETUP)
	@mkdir -p $(@D)
	$(Q)$(LOCKED) $(PY) -m yade_scripts.stages.settle --packing $< --out $@ --model $(MODEL) $(SETTLE_ARGS)
endif

settle: check-params $(MODEL_DIR)/settled.h5 ## gravity settling of the packing (PACKING, N, SEED, MODEL)
# --- end packings ---

# --- user packings ---
# a cubic crystal of equal spheres between tangent walls (yade_scripts/packing/crystal.py), and the checks
# a user's packing must pass to be confined and sheared as it is (yade_scripts/packing/check.py)
##   LATTICE  crystal lattice for `make crystal`: fcc | bcc | sc          (default fcc)
##   CELLS    unit cells per edge of the crystal                         (default 3: 172 fcc spheres)
LATTICE ?= fcc
CELLS   ?= 3
CRYSTAL := $(RUNS)/packings/crystal-$(LATTICE)-c$(CELLS).h5
.PHONY: crystal check-packing

crystal: $(CRYSTAL) ## cubic crystal packing product (LATTICE, CELLS) -> runs/packings/crystal-<LATTICE>-c<CELLS>.h5

# LATTICE and CELLS say what to make (and name the file); nothing is read back from a file's name:
# a crystal is sheared as any packing, PACKING=<its path> PREP=none (give I=1e-5: docs/own-packing.md)
$(CRYSTAL): yade_scripts/packing/crystal.py $(PACK_SRC) | $(SETUP)
	@mkdir -p $(@D)
	$(Q)$(LOCKED) $(PY) -m yade_scripts.packing.crystal --lattice $(LATTICE) --cells $(CELLS) --out $@

# PACKING=aniso or iso (the default aniso): the lab's own packing of N, SEED, at the layout's path
CHECK_PACKING_FILE = $(if $(filter aniso iso,$(PACKING)),$(PACKING_FILE),$(PACKING))
CHECK_PACKING_MISSING = make check-packing: PACKING=$(PACKING) is the lab's own packing of N=$(N), SEED=$(SEED) \
  ($(or $(PACKING_FILE),no path: check N and SEED)), not made yet: make it first ($(if $(PACKING_FILE),make \
  $(PACKING_FILE),make packings N=... SEED=...)), or give PACKING=path/to/packing.h5
check-packing: | $(SETUP) ## check PACKING=path.h5 (or the lab's own aniso|iso packing of N, SEED) for a test as it is (box, φ, overlaps, walls)
	@$(if $(filter aniso iso,$(PACKING)),test -f "$(PACKING_FILE)" || { echo "$(CHECK_PACKING_MISSING)" >&2; exit 2; };) \
	  $(PY) -m yade_scripts.packing.check "$(CHECK_PACKING_FILE)" --periodic $(PERIODIC)

ifeq ($(PREP)/$(BOUNDARY),none/periodic)
$(error PREP=none with BOUNDARY=periodic: a packing tested as it is is confined between walls at its box's faces; allowed: BOUNDARY=walls with PREP=none)
endif
# --- end user packings ---

# --- triaxial ---
# compress: settled packing -> the prepared state (docs/compress.md); triaxial: confine to P, shear at constant p.
DEM_CORE    := yade_scripts/stages/skeleton.py yade_scripts/stages/stepstop.py yade_scripts/scene/observe.py yade_scripts/scene/params.py postprocess/contract/partition.py
# the compression and triaxial stages are packages: each of their modules is a prerequisite
COMPRESS_CODE := $(wildcard yade_scripts/stages/compress/*.py)
TRIAXIAL_CODE := $(wildcard yade_scripts/stages/triaxial/*.py)
.PHONY: compress compress-dense triaxial triaxial-bench threads-bench prep-bench

compress: check-params $(COMPRESSED) ## the PREPARATION of the settled packing (φ_box, φ_bulk, ε, Z, p recorded; docs/preparations.md)
compress-dense: check-params $(MODEL_DIR)/compressed-dense.h5 ## the dense preparation: hand-over, then frictionless to φ_bulk >= 0.636

ifeq ($(BOUNDARY),periodic)
# the periodic cell: the packing's periodic sample (a Powell deposit's bulk slab), compacted
# in the cell (yade_scripts/stages/cell.py: a slab with friction 0.1 along z, a cube frictionless); no settling, no walls
$(MODEL_DIR)/compressed.h5: $(PACKING_FILE) yade_scripts/stages/cell.py yade_scripts/scene/boundary.py $(DEM_CORE) | $(SETUP)
	@mkdir -p $(@D)
	$(Q)$(LOCKED) $(PY) -m yade_scripts.stages.cell --packing $< --model $(MODEL) --out $@
else
$(MODEL_DIR)/compressed.h5: $(MODEL_DIR)/settled.h5 $(COMPRESS_CODE) $(DEM_CORE) | $(SETUP)
	$(Q)$(LOCKED) $(PY) -m yade_scripts.stages.compress --settled $< --model $(MODEL) --out $@
endif

# compressed-<end>.h5: the strain-rate compaction (--preparation compaction) ended with the
# walls at rest (end = walls) or under a stress servo (end = servo): the study's compaction_end
# knob (docs/compress.md); compressed.h5 above is the load hand-over, a different preparation
COMPACTION_ENDS := $(MODEL_DIR)/compressed-walls.h5 $(MODEL_DIR)/compressed-servo.h5
$(COMPACTION_ENDS): $(MODEL_DIR)/compressed-%.h5: $(MODEL_DIR)/settled.h5 $(COMPRESS_CODE) $(DEM_CORE) | $(SETUP)
	$(Q)$(LOCKED) $(PY) -m yade_scripts.stages.compress --settled $< --model $(MODEL) --preparation compaction --relax $* --out $@

# compressed-<name>.h5: a named preparation other than the hand-over (dense, aniso-dense, iso-loose,
# series-r<r>; the file carries its product name, yade_scripts/core/preparations.py; docs/preparations.md)
$(MODEL_DIR)/compressed-%.h5: $(MODEL_DIR)/settled.h5 $(COMPRESS_CODE) $(DEM_CORE) | $(SETUP)
	$(Q)$(LOCKED) $(PY) -m yade_scripts.stages.compress --settled $< --model $(MODEL) --preparation $* --out $@

SHEAR_ARGS := $(if $(MAX_STRAIN),--max-strain $(MAX_STRAIN)) $(if $(RECORD_STRAIN),--record-strain $(RECORD_STRAIN))
# --no-result: `make triaxial` prints the product's result block below (fig_run --print, whether the
# stage ran or not), so the stage's own result line would say the same numbers twice
ifeq ($(PREP),none)
# the packing as it is: checked (yade_scripts/packing/check.py), confined, sheared; no settle, no compress
$(TRIAX).h5: $(PACKING_FILE) $(TRIAXIAL_CODE) yade_scripts/packing/check.py $(DEM_CORE) | $(SETUP)
	@mkdir -p $(@D)
	$(Q)$(LOCKED) $(PY) -m yade_scripts.stages.triaxial --packing $< --prep none --periodic $(PERIODIC) --rotations $(ROTATIONS) \
	  --model $(MODEL) --P-kPa $(P) --I $(I) --out $@ $(if $(strip $(VTK)),--vtk "$(VTK)") $(SHEAR_ARGS) --no-result
else
$(TRIAX).h5: $(COMPRESSED) $(TRIAXIAL_CODE) $(DEM_CORE) | $(SETUP)
	$(Q)$(LOCKED) $(PY) -m yade_scripts.stages.triaxial --compressed $< --model $(MODEL) --P-kPa $(P) --I $(I) \
	  --consolidation $(CONSOLIDATION) --rotations $(ROTATIONS) --boundary $(BOUNDARY) --out $@ \
	  $(if $(strip $(VTK)),--vtk "$(VTK)") $(SHEAR_ARGS) --no-result
endif

$(TRIAX).json: $(TRIAX).h5
	@test -f $@ || { echo "$@ missing: remove $< and rerun" >&2; exit 1; }

$(TRIAX).png: $(TRIAX).h5 postprocess/figures/fig_run.py
	$(Q)$(PY) -m postprocess.figures.fig_run $< --out $(TRIAX) $(if $(Q),--quiet)

.PHONY: check-params
# the first prerequisite of settle, compress and triaxial: make builds prerequisites in order,
# so a bad value stops make before it looks for a rule (serial make; -j may race it)
check-params: | $(SETUP) ## validate P, N, PACKING, SEED, MODEL, I, PREPARATION, CONSOLIDATION and RUNS (writable) before any stage runs
	@$(PY) -m yade_scripts.scene.params --P-kPa "$(P)" --N "$(N)" --packing "$(PACKING)" --seed "$(SEED)" \
	  --model "$(MODEL)" --I "$(I)" --preparation "$(PREPARATION)" --consolidation "$(CONSOLIDATION)" --runs "$(RUNS)"

triaxial: check-params $(TRIAX).png $(TRIAX).json ## confine to P and shear at constant p (HDF5, PNG, JSON); prints the yield point and the peak
	@$(PY) -m postprocess.figures.fig_run --no-figure --print $(TRIAX).h5
	@$(if $(filter none,$(PREP))$(filter periodic,$(BOUNDARY)),,$(PY) -m yade_scripts.stages.compress --report $(COMPRESSED))

##   STATES_PREPARATIONS, STATES_SEEDS, STATES_N, STATES_MODELS  what `make states` builds
##            (default: every named preparation but handover; seeds 1 2 3; N 2000; hertz)
STATES_PREPARATIONS ?=
STATES_SEEDS  ?= 1 2 3
STATES_N      ?= 2000
STATES_MODELS ?= hertz
.PHONY: states
states: $(SETUP) ## build the missing prepared states (STATES_*), write docs/figures/states.csv (every compressed product of a named preparation under RUNS; KEEP=1 keeps its rows not at hand) and print it
	$(PY) -m yade_scripts.orchestration.states --build --runs $(RUNS) --out docs/figures/states.csv --make "$(MAKE_COMMAND)" \
	  $(if $(strip $(STATES_PREPARATIONS)),--preparations $(STATES_PREPARATIONS)) --seeds $(STATES_SEEDS) --N $(STATES_N) \
	  --models $(STATES_MODELS) $(if $(filter-out 0,$(KEEP)),--keep)

triaxial-bench: | $(SETUP) ## particle-steps/s of the triaxial stage vs a bare YADE loop (recording overhead)
	$(PY) benchmarks/bench_triaxial.py

prep-bench: | $(SETUP) ## settle + compress at N, SEED: wall time, steps, particle-steps/s vs bare YADE loops (target <= 60 s at N = 2000); rewrites the cost table's prepare row
	$(PY) benchmarks/bench_prep.py --N $(N) --seed $(SEED)

threads-bench: | $(SETUP) ## ms per DEM step against N (2000, 4000, 8000) with 1 and 2 OpenMP threads
	@for n in 2000 4000 8000; do $(MAKE) --no-print-directory $(RUNS)/packings/aniso-N$$n-s1.h5 SEED=1; done
	$(PY) benchmarks/bench_threads.py
# --- end triaxial ---

# --- loci and figures ---
##   LINES    file lines of TABLE for `make batch`, yade-batch syntax 3,5-7; for `make
##            paper-tables`, the lines of PAPER_TABLE whose runs make the tables (default all)
LINES   ?=
LOCI    := results/loci.h5
FIGDIR  := figures
##   FIG_TABLES  folder `make loci` writes the figures' tables to, and `make figures` draws them in
##            (default results/figures: a run never rewrites the committed tables); the paper
##            campaign's: FIG_TABLES=docs/figures/paper, which `make paper-tables` refreshes from
##            the runs; the step-confined strength campaign's: docs/figures  (default results/figures)
FIG_TABLES ?= results/figures
##   INCLUDE_UNTESTED  1: `make loci` fits the runs made outside the tested ranges too (N, I, P
##            outside yade_scripts/scene/params.py TESTED; their product says outside_tested_range);
##            by default they are left out, one line each                  (default empty: left out)
INCLUDE_UNTESTED ?=
##   KEEP     1: `make loci` and `make paper-tables` keep the rows of FIG_TABLES' committed tables
##            whose runs are not under RUNS: a campaign run in parts, on machines that keep no
##            runs, grows its tables part by part (postprocess/carried.py; docs/campaigns.md);
##            `make states` so keeps docs/figures/states.csv's rows
##            (default empty: the tables hold the runs under RUNS only)
KEEP ?=
# --keep FIG_TABLES/<table> when KEEP is on and the table is there (the first part has none)
keep_arg = $(if $(filter-out 0,$(KEEP)),$(if $(wildcard $(FIG_TABLES)/$(1)),--keep $(FIG_TABLES)/$(1)))
TABLE_FIGURES := fig5 fig6 fig7 fig8 fig_corners fig_fabric fig_checks fig_dem_vs_emt
FIG_COMMON    := postprocess/figures/style.py postprocess/figures/cli.py postprocess/figures/all.py
LOCI_CSVS     := $(foreach t,runs points fits curvature trend,$(FIG_TABLES)/loci_$(t).csv)

.PHONY: loci paper-tables figures paper batch plateau-bench
loci: $(SETUP) ## yield-locus tables results/loci.{h5,_*.csv} from runs/**/triax_P*.h5 (q_T plateau, seeds averaged, fits, EMT beside), then the figures' tables in FIG_TABLES (default results/figures)
	@mkdir -p $(FIG_TABLES)
	$(PY) -m postprocess.loci --runs $(RUNS) --out $(basename $(LOCI)) $(if $(filter-out 0,$(INCLUDE_UNTESTED)),--include-untested) \
	  $(call keep_arg,loci_runs.csv)
	$(PY) -m postprocess.dem_vs_emt --loci $(LOCI) --out $(basename $(LOCI))_dem_vs_emt.csv
	@# the curvature under each yield measure, all pressures and without the overconsolidated 100 kPa
	$(PY) -m postprocess.loci_measures --loci $(basename $(LOCI)) --min-P-kPa 0 200 --out $(FIG_TABLES)/loci_measures.csv
	$(PY) -m postprocess.figures.all --write-tables $(FIG_TABLES) --runs $(RUNS) --loci $(LOCI) $(call keep_arg,partition.csv)
	@# the state each consolidation left at P: the sliding fraction the EMT's premise is checked on
	$(PY) -m postprocess.consolidation --runs $(RUNS) --csv $(FIG_TABLES)/consolidation.csv $(call keep_arg,consolidation.csv) > /dev/null

# the paper campaign's committed tables (docs/figures/<BLOCK>), rewritten only when asked for by name
##   PAPER_TABLES  folder of committed tables `make paper-tables` refreshes   (default
##            docs/figures/<BLOCK>, docs/figures/paper without BLOCK)
PAPER_TABLES ?= docs/figures/$(or $(BLOCK),paper)
# with BLOCK (or LINES), the tables read a view of those lines' runs only (yade_scripts/orchestration/view.py)
PAPER_LINES = $(if $(BLOCK),$(PAPER_LINES_$(BLOCK)),$(LINES))
VIEW        = results/views/$(notdir $(PAPER_TABLES))
paper-tables: FIG_TABLES = $(PAPER_TABLES)
paper-tables: $(SETUP) ## make loci into PAPER_TABLES: refresh a campaign's committed tables from the runs under RUNS (BLOCK=law: docs/figures/law from its lines' runs only)
	$(if $(PAPER_LINES),$(PY) -m yade_scripts.orchestration.view $(PAPER_TABLE) --lines $(PAPER_LINES) --runs $(RUNS) --out $(VIEW))
	@$(MAKE) --no-print-directory loci FIG_TABLES=$(FIG_TABLES) RUNS=$(if $(PAPER_LINES),$(VIEW),$(RUNS))
	@# the elastic-limit loci at W* = 3e-5, 1e-4, 3e-4: the measure's own systematic (a few minutes)
	$(PY) -m postprocess.elastic_level $(FIG_TABLES)/loci_runs.csv --out $(FIG_TABLES)/elastic_level.csv \
	  --runs-out $(FIG_TABLES)/elastic_level_runs.csv $(call keep_arg,elastic_level_runs.csv)

figures: $(TABLE_FIGURES:%=$(FIG_TABLES)/%.pdf) $(if $(wildcard $(FIG_TABLES)/fig_sliding.csv),$(FIG_TABLES)/fig_sliding.pdf) ## Figs. 5-8, the corner states (fig_corners), the fabric series (fig_fabric), size and law (fig_checks) and DEM-vs-EMT from the tables in FIG_TABLES (no run needed: FIG_TABLES=docs/figures/paper, the paper campaign's committed ones); Fig. 4 from its own table (postprocess/figures/fig4.py) if there
	@$(PY) -m postprocess.figures.all --tables $(FIG_TABLES) --outdir $(FIG_TABLES) --only fig4

# a figure is redrawn when its table or its code is newer (the PNG is written beside the PDF)
$(FIG_TABLES)/fig5.pdf $(FIG_TABLES)/fig6.pdf $(FIG_TABLES)/fig7.pdf: $(FIG_TABLES)/fig%.pdf: $(FIG_TABLES)/partition.csv \
  postprocess/figures/fig%.py postprocess/figures/fig_partition.py $(FIG_COMMON) | $(SETUP)
	$(PY) -m postprocess.figures.all --tables $(FIG_TABLES) --outdir $(FIG_TABLES) --only fig$*
$(FIG_TABLES)/fig8.pdf: $(LOCI_CSVS) postprocess/figures/fig8.py $(FIG_COMMON) | $(SETUP)
	$(PY) -m postprocess.figures.all --tables $(FIG_TABLES) --outdir $(FIG_TABLES) --only fig8
# the paper's conditions: the corner states, the fabric series, size and law (skipped, said so, by a table without them)
$(FIG_TABLES)/fig_corners.pdf $(FIG_TABLES)/fig_fabric.pdf $(FIG_TABLES)/fig_checks.pdf: $(FIG_TABLES)/%.pdf: $(LOCI_CSVS) postprocess/figures/%.py \
  postprocess/figures/fig8.py postprocess/loci_measures.py $(FIG_COMMON) | $(SETUP)
	$(PY) -m postprocess.figures.all --tables $(FIG_TABLES) --outdir $(FIG_TABLES) --only $*
$(FIG_TABLES)/fig_dem_vs_emt.pdf: $(FIG_TABLES)/dem_vs_emt.csv postprocess/figures/fig_dem_vs_emt.py \
  postprocess/figures/fig8.py postprocess/dem_vs_emt.py $(EMT_SRC) $(FIG_COMMON) | $(SETUP)
	$(PY) -m postprocess.figures.all --tables $(FIG_TABLES) --outdir $(FIG_TABLES) --only fig_dem_vs_emt
# the sliding during the confinement: its table is written by fig_sliding --export from the products
$(FIG_TABLES)/fig_sliding.pdf: $(FIG_TABLES)/fig_sliding.csv postprocess/figures/fig_sliding.py postprocess/mobilisation.py \
  $(FIG_COMMON) | $(SETUP)
	$(PY) -m postprocess.figures.fig_sliding --table $< --out $(FIG_TABLES)/fig_sliding
$(FIG_TABLES)/partition.csv $(FIG_TABLES)/dem_vs_emt.csv $(LOCI_CSVS):
	@echo "$@ is missing: make loci writes the figures' tables from the runs under RUNS=$(RUNS)" >&2; exit 1

# make paper's last step: paper.table's committed folders made again, from this campaign's runs
PAPER_BLOCK_TABLES = $(if $(filter yade_scripts/tables/paper.table,$(PAPER_TABLE)),$(foreach b,$(PAPER_BLOCKS),\
  $(MAKE) paper-tables BLOCK=$(b) PAPER_TABLES=results/figures/$(b) && $(MAKE) figures FIG_TABLES=results/figures/$(b) &&)) true
paper: $(SETUP) ## run what is missing of the Fig. 8 campaign (PAPER_TABLE), then the tables and figures (make loci, make figures; paper.table's blocks into results/figures/<BLOCK>)
	@# figures from whatever finished even if a job failed; the batch's failure is still the exit status
	@$(MAKE) batch TABLE=$(PAPER_TABLE); status=$$?; \
	  $(MAKE) loci && $(MAKE) figures && $(PAPER_BLOCK_TABLES) || status=1; exit $$status

.PHONY: paper-check
paper-check: | $(SETUP) ## does make paper repeat the committed tables? docs/figures/<BLOCK>/loci_runs.csv against results/figures/<BLOCK>/, run by run (exit 1 if a run moved or is missing)
	@status=0; for b in $(or $(BLOCK),$(PAPER_BLOCKS)); do \
	  $(PY) -m postprocess.reproduce docs/figures/$$b/loci_runs.csv results/figures/$$b/loci_runs.csv || status=1; \
	done; exit $$status

batch: $(SETUP) ## run TABLE through make, JOBS builds at a time (each prepared state once; finished lines skipped); LINES=3,5-7
	$(PY) -m yade_scripts.orchestration.runner table $(TABLE) --jobs "$(JOBS)" --make "$(MAKE_COMMAND)" $(if $(LINES),--lines $(LINES)) \
	  $(if $(filter-out 0,$(DRY_RUN)),--dry-run)

# campaigns on a SLURM cluster (yade_scripts/orchestration/slurm.py; README "Running a campaign")
##   JOBS     builds at a time for `make batch` (one core each)                  (default 1)
##   PARTITION, ACCOUNT, TIME, CPUS, MAX_PARALLEL   sbatch settings of `make slurm`
##            (TIME default: from the study's cost model; CPUS 1; MAX_PARALLEL 8)
##   DRY_RUN  1: `make slurm` prints the estimate and the sbatch scripts, submits nothing;
##            `make batch` prints the builds, runs none
JOBS         ?= 1
# a stage's recipe holds its product's lock file (<product>.lock): a campaign and a `make` typed by
# hand never build one product at once (yade_scripts/orchestration/campaign.py, locked)
LOCKED = $(PY) -m yade_scripts.orchestration.runner locked $@ --
# when this make started: a product whose input this same make rebuilt is rebuilt without a line
# of its own (the input's rebuild said why; VERBOSE=1 says each); a sub-make keeps its parent's
export LAB_MAKE_STARTED := $(or $(LAB_MAKE_STARTED),$(shell date +%s.%N))
PARTITION    ?=
ACCOUNT      ?=
TIME         ?=
CPUS         ?= 1
MAX_PARALLEL ?= 8
DRY_RUN      ?=
.PHONY: slurm status campaign-bench cost-table
slurm: $(SETUP) ## submit TABLE to SLURM: an array of prepared states, then an array of its unfinished lines
	$(PY) -m yade_scripts.orchestration.slurm $(TABLE) $(if $(LINES),--lines $(LINES)) $(if $(PARTITION),--partition $(PARTITION)) \
	  $(if $(ACCOUNT),--account $(ACCOUNT)) $(if $(TIME),--time $(TIME)) --cpus "$(CPUS)" \
	  --max-parallel "$(MAX_PARALLEL)" $(if $(filter-out 0,$(DRY_RUN)),--dry-run)

status: $(SETUP) ## every line of TABLE: done (q/p) / running (ε_q, q/p live) / failed (reason, log) / pending
	@$(PY) -m yade_scripts.orchestration.campaign status $(TABLE) $(if $(LINES),--lines $(LINES))

cost-table: $(SETUP) ## refit the cost model (yade_scripts/orchestration/cost_table.csv): its study rows from the study's report, its campaign rows from the finished products under COST_RUNS (default RUNS); COST_ADD=1 adds them to the table's
	$(PY) -m yade_scripts.orchestration.cost --from-study docs/study/study.json --from-runs $(or $(COST_RUNS),$(RUNS)) \
	  $(if $(filter-out 0,$(COST_ADD)),--add)

campaign-bench: $(SETUP) ## two shear lines at N = 2000, 4000: JOBS=2 (1 thread each) vs JOBS=1 with 2 OpenMP threads
	$(PY) benchmarks/bench_campaign.py

plateau-bench: $(SETUP) ## print the comparison of the q_T plateau detectors (docs/plateau.md)
	$(PY) benchmarks/plateau_methods.py
# --- end loci ---

# --- study ---
##   PLAN     study plan for `make study`: quick | standard | full (docs/study.md) (default quick)
##   BUDGET   minutes after which `make study` starts no new setting          (default 60)
PLAN    ?= quick
BUDGET  ?= 60
.PHONY: study study-report
# the runner's builds call make by its name, not $(MAKE): a recipe line holding $(MAKE) runs even
# under `make -n`, and the runner would then build
study: $(SETUP) ## speed vs accuracy: run what is missing of the study PLAN, then the tables and chart
	@status=0; $(PY) -m yade_scripts.orchestration.study --plan $(PLAN) --budget-minutes $(BUDGET) \
	  --make "$(MAKE_COMMAND)" || status=$$?; $(STUDY_REPORT); exit $$status

# one setting of the study: the study builds it through the table runner (orchestration/study.py)
STUDY_OUT        ?=
STUDY_COMPRESSED ?=
DT_SAFETY        ?= 0.5
ifneq ($(STUDY_OUT),)
$(STUDY_OUT): $(STUDY_COMPRESSED) $(TRIAXIAL_CODE) $(DEM_CORE) | $(SETUP)
	@mkdir -p $(@D)
	$(Q)$(LOCKED) $(PY) -m yade_scripts.stages.triaxial --compressed $< --model $(MODEL) --P-kPa $(P) --I $(I) \
	  --dt-safety $(DT_SAFETY) --record-strain $(RECORD_STRAIN) --out $@
endif

STUDY_REPORT = $(PY) -m postprocess.study --runs runs/study --out docs/study && \
  $(PY) -m postprocess.figures.fig_study --study docs/study/study.json --out docs/figures/study
study-report: $(SETUP) ## convergence tables (docs/study/study.json) and chart (docs/figures/study.*) from runs/study
	$(STUDY_REPORT)
# --- end study ---

.PHONY: state
state: | $(SETUP) ## the named states of the settled, compressed and triaxial products of P, N, SEED, ...: φ, Z, ε and sliding recomputed from their stored positions and contacts beside the products' values (docs/states.md)
	@$(PY) -m postprocess.state $(or $(wildcard $(SETTLED) $(COMPRESSED) $(TRIAX).h5),$(error make state: no product of P=$(P) N=$(N) SEED=$(SEED) MODEL=$(MODEL) yet: make triaxial first))

.PHONY: compare
compare: | $(SETUP) ## compare two products series by series, A=x.h5 B=y.h5 (exit 1 if any series or summary differs)
	@test -n "$(A)" -a -n "$(B)" || { echo "make compare: give A=<product.h5> B=<product.h5>" >&2; exit 2; }
	@$(PY) -m postprocess.compare "$(A)" "$(B)" --summary

.PHONY: clean-runs
clean-runs: ## delete every run product under RUNS (asks no question)
	rm -rf -- "$(RUNS)"
