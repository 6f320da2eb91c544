# Reduced production run at 3,168 atoms (2x2x2 units), from the dense cycle-2 state
# (configs/md/equilibrate_dense_2x2x2_cycle2.yaml -> runs/equilibrate/dense_2x2x2_cycle2).
# Protocol and budget: docs/results/md/README.md, "Reduced production protocol". 0.25 fs (the
# equilibration timestep), checkpoints every 1000 steps: a re-run resumes.
# T0 = 300 K reference 1500 steps (the state is already NPT-equilibrated at 300 K / 1 atm), then
# 350, 375, 400 K (T0 + 50 ... + 100 K), each a 500-step ramp and a 2000-step hold (0.5 ps) at
# 1 atm; L averaged over the last half of each hold. 9,000 steps.
# Four points (with T0) are the fewest the quadratic L(T) fit takes.
name: expansion_dense
smoke: false
input: ../../docs/results/md/dense_2x2x2_cycle2   # the committed dense state (docs/results/md/README.md)
reference_temperature_K: 300
pressure_Pa: 101325
temperatures_K: [350, 375, 400]
reference_steps: 1500
ramp_steps: 500
hold_steps: 2000
average_fraction: 0.5
timestep_s: 2.5e-16
thermo_every: 20
tdamp_s: 2.5e-14
pdamp_s: 2.5e-13
run: {threads: 1, restart_every: 1000}
