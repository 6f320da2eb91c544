name: lj_fcc_bulk
smoke: true
input: ../../../runs/equilibrate/fcc_equilibrate
seeds: [1, 2]
temperature_K: 0.01
strain_rate_per_s: 5.0e9
max_volumetric_strain: 0.025
timestep_s: 1.0e-14
thermo_every: 10
run: {threads: 1}
