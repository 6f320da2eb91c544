# MD speed-accuracy (issue: Trust): ReaxFF polyimide tension, small-strain modulus (fit over
# strain <= 2%) and its spread over 3 velocity seeds vs cost. One row per setting changed from
# the reference row 0 (396 atoms, 0.25 fs, 2e11 /s, 5% strain, no NVT before straining):
# timestep 0.1 fs, strain rate 1e11 /s, run length (1000 NVT steps = 0.25 ps at 300 K before
# straining), atom count 3,168. Needs the dense states first:
#   .venv/bin/mdsph equilibrate configs/md/equilibrate_density_1x1x1.yaml --out runs/equilibrate/density_1x1x1
#   .venv/bin/mdsph equilibrate configs/md/equilibrate_density_2x2x2.yaml --out runs/equilibrate/density_2x2x2
# Regenerate (about 30 min on one core):
#   .venv/bin/mdsph study configs/studies/md_tensile.yaml --out runs/studies/md_tensile
name: md_tensile
stage: tensile
config: ../md/tensile_study.yaml
mode: zip
sweep:
  input: [runs/equilibrate/density_1x1x1, runs/equilibrate/density_1x1x1, runs/equilibrate/density_1x1x1, runs/equilibrate/density_1x1x1, runs/equilibrate/density_2x2x2]
  timestep_s: [2.5e-16, 1.0e-16, 2.5e-16, 2.5e-16, 2.5e-16]
  steps: [1000, 2500, 2000, 1000, 1000]
  strain_rate_per_s: [2.0e11, 2.0e11, 1.0e11, 2.0e11, 2.0e11]
  pre_equilibration_steps: [0, 0, 0, 1000, 0]
metrics:
  - {name: atoms, path: results.n_atoms}
  - {name: max_strain, path: results.max_strain}
  - {name: E_GPa, path: results.small_strain_slope_Pa, scale: 1.0e-9}
  - {name: E_seed_std_GPa, path: results.small_strain_slope_seed_std_Pa, scale: 1.0e-9}
  - {name: katom_steps_per_s, path: results.katom_steps_per_s}
cost: wall_time_s
plots:
  - {x: wall_time_s, y: E_seed_std_GPa, logx: true, name: md_tensile_spread_cost}
