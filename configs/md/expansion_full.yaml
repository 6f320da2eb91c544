# Full scale, paper: NPT at T0 = 300 K, 1 atm; targets T0 + 10 ... T0 + 100 K (our reading of
# "10 K to 100 K in 10 K steps"), 100,000 steps of 0.1 fs each (20k ramp + 80k hold).
name: expansion_full
smoke: false
input: ../../runs/equilibrate/equilibrate_full
reference_temperature_K: 300
pressure_Pa: 101325
temperatures_K: [310, 320, 330, 340, 350, 360, 370, 380, 390, 400]
reference_steps: 100000
ramp_steps: 20000
hold_steps: 80000
average_fraction: 0.5
timestep_s: 1.0e-16
thermo_every: 1000
tdamp_s: 1.0e-14
pdamp_s: 1.0e-13
run: {threads: auto, restart_every: 10000}   # checkpoints ~14 min apart at 2,470 katom-step/s (docs/cluster.md)
