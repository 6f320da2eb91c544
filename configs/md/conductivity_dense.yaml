# Reduced production run at 3,168 atoms (2x2x2 units), from the dense cycle-2 state
# (configs/md/equilibrate_dense_2x2x2_cycle2.yaml -> runs/equilibrate/dense_2x2x2_cycle2).
# Protocol and budget: docs/results/md/README.md, "Reduced production protocol". 0.25 fs (the
# equilibration timestep), checkpoints every 1000 steps: a re-run resumes.
# NPT 300 K / 1 atm 500 steps (the state is already NPT-equilibrated), NVT 500 steps, then
# 6,000 steps (1.5 ps) of Muller-Plathe exchange every 100 steps in 6 blocks of 0.25 ps, the first
# two (0.5 ps) discarded: the profile builds up over them (kappa 11.6, 5.3 W/mK, then 0.7-2.1;
# docs/results/md/README.md). 7,000 steps. The 34 A box holds 12 slabs of 2.8 A (the paper's 4 A would leave 8 slabs, 3
# points per half-profile fit with one bin excluded beside each exchange slab).
name: conductivity_dense
smoke: false
input: ../../docs/results/md/dense_2x2x2_cycle2   # the committed dense state (docs/results/md/README.md)
temperature_K: 300
npt: {enabled: true, steps: 500, pressure_Pa: 101325.0, pdamp_s: 2.5e-13}
equilibration_steps: 500
tdamp_s: 2.5e-14
exchange_every: 100
n_slabs: 12
production_steps: 6000
sample_every: 20
block_steps: 1000
discard_fraction: 0.34
exclude_bins: 1
timestep_s: 2.5e-16
thermo_every: 100
run: {threads: 1, restart_every: 1000}
