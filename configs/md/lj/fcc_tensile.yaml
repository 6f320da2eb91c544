name: lj_fcc_tensile
smoke: true
input: ../../../runs/equilibrate/fcc_equilibrate
seeds: [1, 2]
temperature_K: 0.01
strain_rate_per_s: 1.0e10
steps: 400
timestep_s: 1.0e-14
thermo_every: 20
run: {threads: 1}
