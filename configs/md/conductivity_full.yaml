# Full scale, paper: 300 K, 4 A hot/cold slabs along z, Muller-Plathe exchange, kappa with 2A.
# The paper gives no run length; 1 ns of exchange in 10 blocks after 10 ps NVT is our choice.
name: conductivity_full
smoke: false
input: ../../runs/equilibrate/equilibrate_full
temperature_K: 300
equilibration_steps: 100000
tdamp_s: 1.0e-14
exchange_every: 100
slab_width_m: 4.0e-10
production_steps: 1000000
sample_every: 100
block_steps: 100000
discard_fraction: 0.3
timestep_s: 1.0e-16
thermo_every: 1000
run: {threads: auto}
