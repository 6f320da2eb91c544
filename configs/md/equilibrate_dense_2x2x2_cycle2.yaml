# Continuation of equilibrate_dense_2x2x2.yaml (one compress-anneal cycle straight from
# 0.40 g/cm^3; its final state is committed as docs/results/md/dense_2x2x2/final.data) with a
# second annealing cycle, as the earlier sequential runs did (docs/results/md/README.md: each
# cycle raised the density, 1165 -> 1290 -> 1318 kg/m^3), then a long hold at 300 K / 1 atm for
# the |P| <= 50 MPa window. Starts from the committed data file, so any machine can run it:
#   OMP_NUM_THREADS=1 mdsph equilibrate configs/md/equilibrate_dense_2x2x2_cycle2.yaml \
#       --out runs/equilibrate/dense_2x2x2_cycle2 --quiet
name: polyimide_2x2x2_dense_cycle2
smoke: false
structure:
  kind: data
  path: docs/results/md/dense_2x2x2/final.data   # relative to the working directory: run from the repo root
force_field:
  kind: reaxff
minimize:
  maxiter: 200
  maxeval: 2000
segments:
  - {name: anneal2_600K_20katm, ensemble: npt, steps: 3000, timestep_s: 2.5e-16, temperature_K: 600, pressure_Pa: 2.0265e9, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  - {name: cool2_600_300K_20katm, ensemble: npt, steps: 3000, timestep_s: 2.5e-16, temperature_K: [600, 300], pressure_Pa: 2.0265e9, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  - {name: release2_300K_20katm_1atm, ensemble: npt, steps: 4000, timestep_s: 2.5e-16, temperature_K: 300, pressure_Pa: [2.0265e9, 101325], tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  - {name: hold2_300K_1atm, ensemble: npt, steps: 12000, timestep_s: 2.5e-16, temperature_K: 300, pressure_Pa: 101325, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
thermo_every: 20
tail_fraction: 0.5
run:
  threads: 1
  restart_every: 1000
