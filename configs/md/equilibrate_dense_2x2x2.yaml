# The committed dense starting state of the reduced ReaxFF runs (3,168 atoms = 2x2x2 units).
# Direct route, chosen from the two earlier runs (docs/results/md/README.md): a fast
# compress/release gave 1165 kg/m^3, each anneal under pressure raised the density (1290, then
# 1318). Here the compression *is* the anneal: from 0.40 g/cm^3 straight into 600 K / 20 katm
# (chains rearrange while they pack), cooled under pressure (pressure-densified glass), released
# slowly at 300 K, then held at 300 K / 1 atm until the density is flat within its noise and the
# mean pressure is within +-50 MPa (issue 14 acceptance). Segments may be appended: the run
# resumes from the finished ones.
name: polyimide_2x2x2_dense
smoke: false
structure:
  kind: polyimide
  repeat_units: 3
  replicate: [2, 2, 2]
  initial_density_kg_m3: 400
force_field:
  kind: reaxff
minimize:
  maxiter: 200
  maxeval: 2000
segments:
  - {name: nvt_500K, ensemble: nvt, steps: 500, timestep_s: 2.5e-16, temperature_K: 500, tdamp_s: 2.5e-14}
  - {name: compress_anneal_600K_20katm, ensemble: npt, steps: 5000, timestep_s: 2.5e-16, temperature_K: 600, pressure_Pa: 2.0265e9, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  - {name: cool_600_300K_20katm, ensemble: npt, steps: 2500, timestep_s: 2.5e-16, temperature_K: [600, 300], pressure_Pa: 2.0265e9, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  - {name: release_300K_20katm_1atm, ensemble: npt, steps: 3000, timestep_s: 2.5e-16, temperature_K: 300, pressure_Pa: [2.0265e9, 101325], tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  - {name: hold_300K_1atm, ensemble: npt, steps: 6000, timestep_s: 2.5e-16, temperature_K: 300, pressure_Pa: 101325, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
thermo_every: 20
tail_fraction: 0.5
run:
  threads: 1
  restart_every: 1000
