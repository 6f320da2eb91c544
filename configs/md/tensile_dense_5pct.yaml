# Longer uniaxial-stress tension at 3,168 atoms from the committed dense state (2026-12-21,
# second session; docs/results/md/README.md, "Tension to 5 %"). Differences from
# tensile_dense.yaml, and why:
#  * 5 % instead of 3 % (20,000 steps): at a fixed rate the slope error falls as D^-1.5;
#  * 2,000 steps (0.5 ps) of NPT aniso at 300 K / 1 atm before step 0: the box shape relaxes
#    before y and z are barostatted (the 3 % run's lateral box started with a pre-stress);
#  * a thermo row every 10 steps (2.5 fs) instead of 20: more, partly correlated, stress rows.
# Checkpoints every 1000 steps: a re-run (or a later session, from a committed work dir) resumes.
name: tensile_dense_5pct
smoke: false
input: ../../docs/results/md/dense_2x2x2_cycle2   # the committed dense state
seeds: [101]
temperature_K: 300
strain_rate_per_s: 1.0e10
steps: 20000
timestep_s: 2.5e-16
thermo_every: 10
pre_equilibration_steps: 2000
pre_equilibration_ensemble: npt
mode: uniaxial_stress
lateral: {kind: nose_hoover, pressure_Pa: 101325.0, pdamp_s: 2.5e-13}
small_strain_max: 0.05
run: {threads: 1, restart_every: 1000}
