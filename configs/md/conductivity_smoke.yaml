# Smoke: 100 NVT + 400 NVE steps with exchange every 10 steps, 2 blocks (not converged, not physical).
name: conductivity_smoke
smoke: true
input: ../../runs/equilibrate/equilibrate_smoke
temperature_K: 300
equilibration_steps: 100
exchange_every: 10
slab_width_m: 4.0e-10
production_steps: 400
sample_every: 10
block_steps: 200
discard_fraction: 0.0
timestep_s: 2.5e-16
thermo_every: 10
run:
  threads: 1
