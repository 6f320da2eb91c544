# Reduced production run at 3,168 atoms (2x2x2 units), from the dense cycle-2 state
# (configs/md/equilibrate_dense_2x2x2_cycle2.yaml -> runs/equilibrate/dense_2x2x2_cycle2).
# Protocol and budget: docs/results/md/README.md, "Reduced production protocol". 0.25 fs (the
# equilibration timestep), checkpoints every 1000 steps: a re-run resumes.
# Triaxial 1e10 /s (twice the paper's 5e9 /s) to +2.5% volume (3,306 steps), 1 seed.
name: bulk_dense
smoke: false
input: ../../docs/results/md/dense_2x2x2_cycle2   # the committed dense state (docs/results/md/README.md)
seeds: [101]
temperature_K: 300
strain_rate_per_s: 1.0e10
max_volumetric_strain: 0.025
timestep_s: 2.5e-16
thermo_every: 20
run: {threads: 1, restart_every: 1000, executor: {kind: serial}}
