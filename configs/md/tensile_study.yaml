# Base of the MD speed-accuracy study (configs/studies/md_tensile.yaml): uniaxial x tension of
# the dense ReaxFF states (equilibrate_density_1x1x1.yaml: 396 atoms; equilibrate_density_2x2x2:
# 3,168 atoms) to 5% strain, 3 seeds. Strain rate 2e11 /s (40x the paper's 5e9 /s) so one point
# costs minutes, not days; the study measures what the rate, the timestep, the atom count and the
# strain range do to the small-strain modulus and its spread across seeds.
name: tensile_study
smoke: false
input: ../../runs/equilibrate/density_1x1x1
seeds: [101, 202, 303]
temperature_K: 300
strain_rate_per_s: 2.0e11
steps: 1000
timestep_s: 2.5e-16
thermo_every: 10
run:
  threads: 1
  executor: {kind: serial}
