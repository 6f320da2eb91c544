# Smoke: 2 seeds to +2.5% volume in ~200 steps (strain rate raised; not physical).
name: bulk_smoke
smoke: true
input: ../../runs/equilibrate/equilibrate_smoke
seeds: [101, 202]
temperature_K: 300
strain_rate_per_s: 1.65e11
max_volumetric_strain: 0.025
timestep_s: 2.5e-16
thermo_every: 10
run:
  threads: 1
