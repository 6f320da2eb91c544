# Full scale, paper: equilibrated at 300 K and 1 atm (NPT), then 4 A hot/cold slabs along z,
# Muller-Plathe exchange (NVE), kappa with 2A. The paper gives no run lengths; ours: 10 ps NPT
# (100,000 steps of 0.1 fs), 10 ps NVT at the NPT's final box, then 100 ps of exchange
# (1,000,000 steps) in 10 blocks of 10 ps, the first 30% discarded; kappa +- the standard error
# of the 7 remaining per-block values.
name: conductivity_full
smoke: false
input: ../../runs/equilibrate/equilibrate_full
temperature_K: 300
npt: {enabled: true, steps: 100000, pressure_Pa: 101325.0}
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
