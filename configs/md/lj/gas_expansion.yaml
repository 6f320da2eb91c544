name: lj_gas_expansion
smoke: true
input: ../../../runs/equilibrate/gas_equilibrate
reference_temperature_K: 239.6
pressure_Pa: 8.3894e5          # rho* kB T0 = 0.02 eps/sigma^3 for argon
temperatures_K: [299.5, 359.4]
reference_steps: 30000
ramp_steps: 2000
hold_steps: 30000
average_fraction: 0.8
timestep_s: 2.0e-14
thermo_every: 50
tdamp_s: 2.0e-12
pdamp_s: 2.0e-11
run: {threads: 1}
