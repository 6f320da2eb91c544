# Reduced production run at 3,168 atoms (2x2x2 units), from the dense cycle-2 state
# (configs/md/equilibrate_dense_2x2x2_cycle2.yaml -> runs/equilibrate/dense_2x2x2_cycle2).
# Protocol and budget: docs/results/md/README.md, "Reduced production protocol". 0.25 fs (the
# equilibration timestep), checkpoints every 1000 steps: a re-run resumes.
# Uniaxial stress (E and nu directly): x at 1e10 /s (twice the paper's 5e9 /s: at a fixed budget
# the modulus is noise-limited and its error falls with the strain range, see the README), y and z
# at 1 atm (Nose-Hoover nph, no thermostat as the paper's NVE), one seed to 3% strain (12,000 steps).
name: tensile_dense
smoke: false
input: ../../docs/results/md/dense_2x2x2_cycle2   # the committed dense state (docs/results/md/README.md)
seeds: [101]
temperature_K: 300
strain_rate_per_s: 1.0e10
steps: 12000
timestep_s: 2.5e-16
thermo_every: 20
mode: uniaxial_stress
lateral: {kind: nose_hoover, pressure_Pa: 101325.0, pdamp_s: 2.5e-13}
small_strain_max: 0.02
run: {threads: 1, restart_every: 1000}
