# Smoke: 100-step NPT at T0, three targets with 50-step ramp + 100-step hold (not physical;
# 4 points so that the fit stage can make its quadratic L(T) fit).
name: expansion_smoke
smoke: true
input: ../../runs/equilibrate/equilibrate_smoke
reference_temperature_K: 300
pressure_Pa: 101325
temperatures_K: [330, 360, 390]
reference_steps: 100
ramp_steps: 50
hold_steps: 100
average_fraction: 0.5
timestep_s: 2.5e-16
thermo_every: 10
tdamp_s: 2.5e-14
pdamp_s: 2.5e-13
run:
  threads: 1
