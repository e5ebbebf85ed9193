# One entry point per task. `make test` and `make demo` work from a fresh clone: they create
# .venv and install everything first, every package at the version constraints.txt pins
# (torch's CPU build among them; `make lock` regenerates the pins).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
SAMPLE_SEED := 7

# The data from outside the repository (real_logs/intel_lab for `make intel` and
# bench/bench_import.py, room_segmentation/ for `make bench-rooms`): one setting, exported to
# the benchmarks and tools. A relative path is taken from the repository root.
THRUNMAP_DATA ?= ../shared/data
export THRUNMAP_DATA

.PHONY: install lock test test-fast lint demo demo-figures bench bench-rooms sample-logs model map-scores topology topology-truth topology-mapped topology-figures tune-localize localize-experiments smooth-experiments explore intel loss-tables regen-golden table2 table3 figures clean

# The package in editable mode with the extras dev (test and lint tools) and train (torch, for
# train-net), every dependency at its pinned version.
install: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[dev,train]'
	touch $(STAMP)

# constraints.txt, the pins of `make install` (CI, the golden figures): pip-compile resolves
# pyproject.toml with the extras dev and train under constraints.in (torch 2.13.0, the CPU
# build), in a venv of its own under build/. Existing pins are kept where they still fit;
# `make lock LOCK_ARGS=--upgrade` moves every package to its newest release. Resolved with
# CPython 3.11 on Linux x86-64 (docs/install.md).
LOCK_VENV ?= build/lock-venv
LOCK_TOOLS := pip==26.3.1 pip-tools==7.7.0
LOCK_ARGS ?=
lock:
	$(PYTHON) -m venv $(LOCK_VENV)
	$(LOCK_VENV)/bin/python -m pip install --quiet --disable-pip-version-check $(LOCK_TOOLS)
	CUSTOM_COMPILE_COMMAND='make lock' $(LOCK_VENV)/bin/pip-compile --quiet $(LOCK_ARGS) \
		--extra dev --extra train --constraint constraints.in --strip-extras --allow-unsafe \
		--no-emit-index-url --no-emit-find-links --no-emit-trusted-host \
		--output-file constraints.txt pyproject.toml
	@if grep -Eqi '^(nvidia-|cuda-|triton)' constraints.txt; then \
		echo "constraints.txt pins CUDA packages (nvidia-*, cuda-*, triton): torch's CPU build was not used" >&2; \
		exit 1; fi

test: install
	$(BIN)/python -m pytest -q

# The suite without the tests marked slow (the sample-log regression, network training).
test-fast: install
	$(BIN)/python -m pytest -q -m "not slow"

lint: install
	$(BIN)/ruff check cli thrunmap tests bench tools
	$(BIN)/ruff format --check cli thrunmap tests bench tools
	$(BIN)/mypy

# The main job end to end on the bundled default world, in under a minute once installed: a
# 4-minute mapping run in map1 and a picture of it, the sonar interpretations of two scans
# (Fig. 3), the map built while tracking the pose (Fig. 5: dead reckoning beside
# localization), its topology (Fig. 13-14), one route planned with it (the hierarchical path
# beside the grid-optimal one) and the loss over start/goal pairs 8 cells apart (Fig. 18).
# One line per stage; each command's JSON result is kept as out/demo/STAGE.json. The route's
# points are in the localized map's frame, whose origin is the robot's start, (16.5, 10.5) in
# map1: from the west end of the hall to the east room.
DEMO := out/demo
DEMO_DURATION := 240
DEMO_FROM := -14.5,-8.5
DEMO_TO := 12.5,-8
DEMO_SPACING := 8
# $(call demo_stage,STAGE,ARGUMENTS): thrunmap ARGUMENTS --json, its result kept and summarised.
demo_stage = $(BIN)/thrunmap $(2) --json > $(DEMO)/$(1).json && \
	$(BIN)/python tools/demo_summary.py $(1) $(DEMO)/$(1).json
demo: install
	rm -rf $(DEMO) && mkdir -p $(DEMO)
	@$(call demo_stage,simulate,simulate -q --world map1 --duration $(DEMO_DURATION) --seed 1 --out $(DEMO)/map1.mcap)
	@$(call demo_stage,info,info $(DEMO)/map1.mcap --png $(DEMO)/map1_run.png)
	@$(call demo_stage,interpret,interpret $(DEMO)/map1.mcap --scan 100 --scan 600 --out $(DEMO)/fig3.png)
	@$(call demo_stage,localize,localize -q $(DEMO)/map1.mcap --out $(DEMO)/localized)
	@$(call demo_stage,topology,extract-topology -q $(DEMO)/localized --prune --out $(DEMO)/topology)
	@$(call demo_stage,plan,plan -q $(DEMO)/topology --from $(DEMO_FROM) --to $(DEMO_TO) --png $(DEMO)/plan.png)
	@$(call demo_stage,loss,evaluate-loss -q $(DEMO)/topology --spacing $(DEMO_SPACING) --out $(DEMO)/loss)
	@echo "pictures:  $(DEMO)/map1_run.png $(DEMO)/fig3.png $(DEMO)/localized/localize.png"
	@echo "           $(DEMO)/topology/topology.png $(DEMO)/plan.png $(DEMO)/loss/loss.png"

# The demo's pictures that README.md shows, regenerated: docs/img/demo_*.png.
demo-figures: demo
	cp $(DEMO)/localized/localize.png docs/img/demo_localize.png
	cp $(DEMO)/topology/topology.png docs/img/demo_topology.png
	cp $(DEMO)/plan.png docs/img/demo_plan.png
	cp $(DEMO)/loss/loss.png docs/img/demo_loss.png

bench: install
	$(BIN)/python bench/bench_logs.py
	$(BIN)/python bench/bench_interpret.py
	$(BIN)/python bench/bench_build_grid.py
	$(BIN)/python bench/bench_localize.py
	$(BIN)/python bench/bench_smooth.py
	$(BIN)/python bench/bench_import.py
	$(BIN)/python bench/bench_planning.py
	$(BIN)/python bench/bench_explore.py
	$(BIN)/python bench/bench_loss.py
	$(BIN)/python bench/bench_room_segmentation.py

# The default sonar networks shipped in the package (fixed seed; minutes on 2 cores each).
MODELS := thrunmap/models
model: install
	mkdir -p $(MODELS)
	$(BIN)/thrunmap train-net --sonars 24 --seed 0 --out $(MODELS)/sonar24.npz --force
	$(BIN)/thrunmap train-net --sonars 16 --seed 0 --out $(MODELS)/sonar16.npz --force

# The committed logs in sample_logs/ (see sample_logs/README.md); fixed seeds, so a rerun
# reproduces them byte for byte.
sample-logs: install
	$(BIN)/thrunmap simulate -q --world map1 --duration 120 --seed $(SAMPLE_SEED) --out sample_logs/map1_sonar.mcap --force
	$(BIN)/thrunmap simulate -q --world loop --duration 120 --seed $(SAMPLE_SEED) --laser 180 --out sample_logs/loop_sonar_laser.mcap --force
	$(BIN)/thrunmap simulate -q --world door --duration 150 --seed $(SAMPLE_SEED) --sonars 16 --out sample_logs/door_sonar16.mcap --force

clean:
	rm -rf out .pytest_cache .mypy_cache .ruff_cache

# Map scores of the network against the classic model with true poses: one tour each of map1,
# map2, map3 and the held-out office:2000..2004 (seed 1), at the paper's resolutions, with the
# "walls" and the paper's integration (tools/map_scores.py): results/map_scores.md and .json.
RUNS := results/runs
RES_map1 := 0.15
RES_map2 := 0.10
RES_map3 := 0.15
$(RUNS)/%.mcap: | install
	mkdir -p $(RUNS)
	$(BIN)/thrunmap simulate -q --world $* --seed 1 --out $@ --force
.PRECIOUS: $(RUNS)/%.mcap
# Keep every intermediate file of the pattern rules (maps, topologies, logs): they are results.
.SECONDARY:
map-scores: install
	mkdir -p results
	$(BIN)/python tools/map_scores.py --runs $(RUNS) --out results \
		--figure docs/img/map1_integration.png | tee results/map_scores.md
	cp $(RUNS)/map1_network_walls/map.png docs/img/map1_network.png
	cp $(RUNS)/map1_network_walls/map_relief.png docs/img/map1_relief.png

# Topologies of the ground-truth C-space of map1, map2, map3 at the paper's resolutions,
# unpruned and pruned (results/topology/NAME/).
TOPO := results/topology
$(TOPO)/gt_%/map.npz: | install
	$(BIN)/thrunmap worlds $* --export-map $(@D) --resolution $(RES_$*) --force
$(TOPO)/%/topology.json: $(TOPO)/gt_%/map.npz
	$(BIN)/thrunmap extract-topology $(<D) --prune --out $(@D) --force
topology: $(foreach w,map1 map2 map3,$(TOPO)/$(w)/topology.json)

# extract-topology on the ground-truth C-space of procedural office floors office:0..39 at
# 0.10 and 0.15 m, against the rooms, doors and corridors they were drawn from (doors found,
# lines across rooms and corridors, rotations and mirrors, room recall and precision).
TRUTH_SEEDS := 60
TRUTH_TURNS := 0,1,2,3,5,10,20,30,45
topology-truth: install
	mkdir -p results
	$(BIN)/python tools/topology_truth.py --seeds $(TRUTH_SEEDS) --resolutions 0.10,0.15 --turns $(TRUTH_TURNS) | tee results/topology_truth.md
# The same checks on sonar maps of the five held-out offices (one tour each, seed 1, localize
# --smooth; the logs are map-scores'), placed by their anchor and aligned on the truth; and
# the same offices turned by 20 degrees before they are toured.
MAPPED_OFFICES := 2000,2001,2002,2003,2004
MAPPED_TURNS := 0,20
topology-mapped: install
	mkdir -p results
	$(BIN)/python tools/topology_truth.py --mapped $(MAPPED_OFFICES) --turns $(MAPPED_TURNS) --runs $(RUNS) | tee results/topology_mapped.md

# The pictures of docs/topology.md: each step of extract-topology on office floors (fixed seeds).
topology-figures: install
	$(BIN)/python tools/topology_figures.py --out docs/img

# Tables 2 and 3 on the ground-truth topologies, with at least the paper's number of
# experiments per map (start/goal grids every SPACING_map cells).
LOSS := results/loss
SPACING_map1 := 2.34
SPACING_map2 := 3.8
SPACING_map3 := 2.9
$(LOSS)/%_unpruned/loss.json: $(TOPO)/%/topology.json
	$(BIN)/thrunmap evaluate-loss $(<D) --spacing $(SPACING_$*) --paper $* --out $(@D) --force
$(LOSS)/%_pruned/loss.json: $(TOPO)/%/topology.json
	$(BIN)/thrunmap evaluate-loss $(<D) --pruned --spacing $(SPACING_$*) --paper $* --out $(@D) --force
$(LOSS)/%_metric/loss.json: $(TOPO)/%/topology.json
	$(BIN)/thrunmap evaluate-loss $(<D) --metric --spacing $(SPACING_$*) --paper $* --out $(@D) --force
loss-tables: $(foreach w,map1 map2 map3,$(LOSS)/$(w)_unpruned/loss.json $(LOSS)/$(w)_pruned/loss.json $(LOSS)/$(w)_metric/loss.json)
	$(BIN)/python tools/loss_tables.py $(LOSS)

# Localization: the gains chosen on training worlds (office:0..2), and the experiments of
# docs/localization.md (map1 15 minutes, the loop with laser and sonar).
tune-localize: install
	mkdir -p results
	$(BIN)/python tools/tune_localize.py --seeds 0,1,2,3,4,5 --out results/tune_localize | tee results/tune_localize.md
localize-experiments: install
	$(BIN)/python tools/localize_experiments.py --out results
# Forward tracking against localize --smooth on the same runs (docs/localization.md).
smooth-experiments: install
	$(BIN)/python tools/smooth_experiments.py --out results

# Exploration of map1, map2, map3 and campus, the planner's cost per update, and the door
# experiment (docs/exploration.md): results/explore.md; runs and pictures in results/explore_runs.
explore: results/explore.md

results/explore.md: tools/explore_experiments.py | install
	$(BIN)/python tools/explore_experiments.py --out results

# The Intel Research Lab (a real laser log, $(THRUNMAP_DATA)/real_logs/intel_lab): import with
# drifted odometry, localize with the laser, extract the topology, score the relation metric.
INTEL_DATA := $(THRUNMAP_DATA)/real_logs/intel_lab
INTEL := results/intel
INTEL_OFFSET := -976052857.337
$(INTEL)/intel.mcap: | install
	@test -f $(INTEL_DATA)/intel-corrected.log.gz || { echo "make intel: \
	intel-corrected.log.gz not found under $(INTEL_DATA); set THRUNMAP_DATA" >&2; exit 1; }
	mkdir -p $(INTEL)
	$(BIN)/thrunmap import carmen $(INTEL_DATA)/intel-corrected.log.gz --odometry-from laser \
		--drift 1 --seed 1 --truth-from-scans --tum $(INTEL)/reference.tum --out $@ --force
$(INTEL)/localized/trajectory.tum: $(INTEL)/intel.mcap
	$(BIN)/thrunmap localize $< --sensor laser --resolution 0.1 --smooth --out $(@D) --force
$(INTEL)/topology/topology.json: $(INTEL)/localized/trajectory.tum
	$(BIN)/thrunmap extract-topology $(<D) --prune --out $(@D) --force
$(INTEL)/relations.md: $(INTEL)/localized/trajectory.tum tools/intel_report.py
	$(BIN)/python tools/intel_report.py $(INTEL) $(INTEL_DATA)/intel.relations $(INTEL_OFFSET) \
		$(INTEL_DATA)/intel-corrected.log.gz 2 3 4 5
intel: $(INTEL)/topology/topology.json $(INTEL)/relations.md

# Tables 2 and 3 end to end: the one-tour mapping runs of map1-3 (seed 1, the logs of
# map-scores), localized with sonar at the paper's resolutions, their topologies, and the loss
# experiment with at least the paper's number of pairs; beside them the same on the
# ground-truth C-space (loss-tables). Every stage is a file target (make -j2 works).
# MAPPING=explore takes the mapping runs from exploration instead (`thrunmap explore`, as
# the paper's robot mapped), into results/explore_tables.
MAPPING ?= tour
EXPLORED := results/explored
ifeq ($(MAPPING),explore)
MAPPED := results/mapped_explore
MAPPING_LOGS := $(EXPLORED)
TABLES := results/explore_tables
MAPPED_WHAT := localized sonar maps of one exploration, seed 1
else
MAPPED := results/mapped
MAPPING_LOGS := $(RUNS)
TABLES := results
MAPPED_WHAT := localized sonar maps of one tour, seed 1
endif
$(EXPLORED)/%.mcap: | install
	mkdir -p $(@D)
	$(BIN)/thrunmap explore -q --world $* --seed 1 --duration 1800 --png $(EXPLORED)/$*_fig12.png --out $@ --force
# The mapping runs are localized forward and then re-estimated backwards with loop closures
# (localize --smooth, docs/localization.md); LOCALIZE_SMOOTH= localizes forward only, as the
# paper did.
LOCALIZE_SMOOTH ?= --smooth
$(MAPPED)/%_loc/map.npz: $(MAPPING_LOGS)/%.mcap
	mkdir -p $(MAPPED)
	$(BIN)/thrunmap localize $< -q --resolution $(RES_$*) $(LOCALIZE_SMOOTH) --out $(@D) --force
$(MAPPED)/%_topo/topology.json: $(MAPPED)/%_loc/map.npz
	$(BIN)/thrunmap extract-topology $(<D) --prune --out $(@D) --force
$(MAPPED)/%_unpruned/loss.json: $(MAPPED)/%_topo/topology.json
	$(BIN)/thrunmap evaluate-loss $(<D) -q --spacing $(SPACING_$*) --paper $* --out $(@D) --force
$(MAPPED)/%_pruned/loss.json: $(MAPPED)/%_topo/topology.json
	$(BIN)/thrunmap evaluate-loss $(<D) -q --pruned --spacing $(SPACING_$*) --paper $* --out $(@D) --force
$(MAPPED)/%_metric/loss.json: $(MAPPED)/%_topo/topology.json
	$(BIN)/thrunmap evaluate-loss $(<D) -q --metric --spacing $(SPACING_$*) --paper $* --out $(@D) --force
MAPPED_LOSS := $(foreach w,map1 map2 map3,$(MAPPED)/$(w)_unpruned/loss.json $(MAPPED)/$(w)_pruned/loss.json $(MAPPED)/$(w)_metric/loss.json)
$(TABLES)/table2.md $(TABLES)/table3.md: $(MAPPED_LOSS) loss-tables tools/loss_tables.py
	mkdir -p $(TABLES)
	$(BIN)/python tools/loss_tables.py $(LOSS) --mapped $(MAPPED) --out $(TABLES) --what "$(MAPPED_WHAT)"
table2 table3: $(TABLES)/table2.md

# People walking through map1 (moving obstacles, docs/dynamic.md): the map from true poses and
# localization with no people, the world's 2 and a crowd of 10, seeds 1-3: results/people.md
# and results/people.json, the runs in results/people_runs, the picture docs/img/people_maps.png.
.PHONY: people
people: results/people.md

results/people.md: tools/people_experiment.py | install
	$(BIN)/python tools/people_experiment.py --out results --figure docs/img/people_maps.png

# The paper's figures from our own runs.
FIG := $(TABLES)/figures
$(MAPPED)/loop.mcap: | install
	mkdir -p $(MAPPED)
	$(BIN)/thrunmap simulate -q --world loop --laser 180 --seed 2 --out $@ --force
$(MAPPED)/loop_loc/localize.png: $(MAPPED)/loop.mcap
	$(BIN)/thrunmap localize $< -q --sensor laser --out $(@D) --force
$(FIG)/fig3_interpretations.png: $(RUNS)/map1.mcap
	mkdir -p $(FIG)
	$(BIN)/thrunmap interpret $< --scan 40 --scan 300 --scan 500 --out $@ --force
$(FIG)/fig4_map1_relief.png: $(MAPPED)/map1_loc/map.npz
	mkdir -p $(FIG) && cp $(<D)/map_relief.png $@
$(FIG)/fig5_map1_localization.png: $(MAPPED)/map1_loc/map.npz
	mkdir -p $(FIG) && cp $(<D)/localize.png $@
$(FIG)/fig9_%_map.png: $(MAPPED)/%_loc/map.npz
	mkdir -p $(FIG) && cp $(<D)/map.png $@
$(FIG)/fig10_loop_laser.png: $(MAPPED)/loop_loc/localize.png
	mkdir -p $(FIG) && cp $< $@
$(FIG)/fig12_map1_exploration.png: $(EXPLORED)/map1.mcap
	mkdir -p $(FIG) && cp $(EXPLORED)/map1_fig12.png $@
$(FIG)/fig13-16_%_topology_mapped.png: $(MAPPED)/%_topo/topology.json
	mkdir -p $(FIG) && cp $(<D)/topology.png $@
$(FIG)/fig13-16_%_topology_ground_truth.png: $(TOPO)/%/topology.json
	mkdir -p $(FIG) && cp $(<D)/topology.png $@
$(FIG)/fig18_map1_loss.png: $(MAPPED)/map1_unpruned/loss.json
	mkdir -p $(FIG) && cp $(<D)/loss.png $@
$(FIG)/fig19_map2_loss.png: $(MAPPED)/map2_unpruned/loss.json
	mkdir -p $(FIG) && cp $(<D)/loss.png $@
$(FIG)/fig20_map3_loss.png: $(MAPPED)/map3_unpruned/loss.json
	mkdir -p $(FIG) && cp $(<D)/loss.png $@
# Where map2's localized map is wrong for a planner, placed by its first pose and aligned on
# the truth (score-map --png, docs/occupancy.md).
$(FIG)/map2_errors_anchor.png: $(MAPPED)/map2_loc/map.npz
	mkdir -p $(FIG) && $(BIN)/thrunmap score-map $(<D) $(MAPPING_LOGS)/map2.mcap --png $@ --force > /dev/null
$(FIG)/map2_errors_aligned.png: $(MAPPED)/map2_loc/map.npz
	mkdir -p $(FIG) && $(BIN)/thrunmap score-map $(<D) $(MAPPING_LOGS)/map2.mcap --align --png $@ --force > /dev/null
FIGURES := $(FIG)/fig3_interpretations.png $(FIG)/fig4_map1_relief.png \
	$(FIG)/fig5_map1_localization.png $(FIG)/fig9_map2_map.png $(FIG)/fig9_map3_map.png \
	$(FIG)/fig10_loop_laser.png $(FIG)/fig12_map1_exploration.png \
	$(foreach w,map1 map2 map3,$(FIG)/fig13-16_$(w)_topology_mapped.png $(FIG)/fig13-16_$(w)_topology_ground_truth.png) \
	$(FIG)/fig18_map1_loss.png $(FIG)/fig19_map2_loss.png $(FIG)/fig20_map3_loss.png \
	$(FIG)/map2_errors_anchor.png $(FIG)/map2_errors_aligned.png
figures: $(FIGURES)

# The regression figures of the sample logs (tests/test_regression.py compares against them).
regen-golden: install
	$(BIN)/python tools/regression.py --write tests/golden/regression.json

bench-rooms: install
	$(BIN)/python bench/bench_room_segmentation.py
