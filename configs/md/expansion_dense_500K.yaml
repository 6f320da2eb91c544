# Reduced production run at 3,168 atoms (2x2x2 units), from the committed dense cycle-2 state,
# with a protocol chosen from the first (0.5 ps hold) run's volume trace
# (docs/results/md/README.md, "Thermal expansion to 500 K"):
# * the first run's L(t) oscillates with the Nose-Hoover barostat (period ~0.7 ps at
#   pdamp = 0.25 ps, +-0.1 % in L), so a 0.5 ps hold averaged less than one period. Here pdamp =
#   0.1 ps (400 steps, inside LAMMPS's 100-1000-step advice): the oscillation is ~2.5x faster,
#   and the 0.75 ps averaged per point spans a few periods;
# * the signal is widened from 100 K to 200 K (T0, T0 + 50, + 100, + 200 K); the
#   insulation plate's polyimide spans 300-500 K, and 500 K is the paper's own equilibration
#   temperature, at which its network is stable;
# * T0 = 300 K is itself a target (reference_in_series: false): the reference run gained
#   1.7 % of density over its 4,000 steps (a structural drift at 300 K / 1 atm, seen when this run
#   started), so every point of the series has the same history (1,000-step ramp + 5,000-step
#   hold from the reference's end) and a drift common to all cancels in L(T) - L(T0); the
#   reference tail is reported beside the series (its offset from the T0 target measures the drift);
# * four targets on two workers (one OpenMP thread each): two rounds of 1,000-step ramp +
#   5,000-step hold; length = mean over the last 60 % (3,000 steps) of each hold. 450 K was
#   dropped for the T0 target (four targets fill two rounds; 350 and 400 K had started, so they
#   stay first in the list and resume).
# 0.25 fs (the equilibration timestep); checkpoints every 1000 steps: a re-run resumes.
# Total 28,000 steps = 8.9e7 atom-steps.
name: expansion_dense_500K
smoke: false
input: ../../docs/results/md/dense_2x2x2_cycle2   # the committed dense state (docs/results/md/README.md)
reference_temperature_K: 300
pressure_Pa: 101325
temperatures_K: [350, 400, 300, 500]   # run order: the two started first
reference_in_series: false
reference_steps: 4000
ramp_steps: 1000
hold_steps: 5000
average_fraction: 0.6
timestep_s: 2.5e-16
thermo_every: 20
tdamp_s: 2.5e-14
pdamp_s: 1.0e-13
run: {threads: 1, restart_every: 1000, executor: {workers: 2}}
