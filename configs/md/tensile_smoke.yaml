# Smoke: 2 seeds x 200 steps on the smoke equilibrate output (strain rate raised so the run strains 1%).
name: tensile_smoke
smoke: true
input: ../../runs/equilibrate/equilibrate_smoke
seeds: [101, 202]
temperature_K: 300
strain_rate_per_s: 2.0e11
steps: 200
timestep_s: 2.5e-16
thermo_every: 10
run:
  threads: 1
