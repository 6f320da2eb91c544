name: lj_liquid_kappa
smoke: true
input: ../../../runs/equilibrate/liquid_equilibrate
temperature_K: 161.73
equilibration_steps: 2000
tdamp_s: 1.0e-12
exchange_every: 60
n_slabs: 20
production_steps: 30000
sample_every: 20
block_steps: 3000
discard_fraction: 0.3
timestep_s: 1.0e-14
thermo_every: 120
run: {threads: 1}
