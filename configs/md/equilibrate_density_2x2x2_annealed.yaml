# Second attempt at the reduced ReaxFF density (3,168 atoms): the first run
# (equilibrate_density_2x2x2.yaml, 13,000 steps) levelled off at 1.165 g/cm^3 at P ~ 0 after a
# fast release from 30 katm. This config keeps those five segments unchanged (so it resumes
# from that run's finished segments: copy its run directory) and appends an annealing cycle:
# hold at 600 K under 20 katm so the chains can rearrange in the packed state, cool to 300 K
# under pressure (pressure-densified glass), release slowly at 300 K, then hold at 1 atm.
# Acceptance: final density (mean of the last half of the last segment) within 5% of 1.36 g/cm^3.
name: polyimide_2x2x2_density_annealed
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
  - {name: nvt_500K, ensemble: nvt, steps: 1000, timestep_s: 2.5e-16, temperature_K: 500, tdamp_s: 2.5e-14}
  - {name: compress_500K_30katm, ensemble: npt, steps: 4000, timestep_s: 2.5e-16, temperature_K: 500, pressure_Pa: 3.03975e9, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  - {name: release_ramp_300K_1atm, ensemble: npt, steps: 2000, timestep_s: 2.5e-16, temperature_K: [500, 300], pressure_Pa: [3.03975e9, 101325], tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  - {name: npt_300K_1atm, ensemble: npt, steps: 2000, timestep_s: 2.5e-16, temperature_K: 300, pressure_Pa: 101325, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  # appended after the first four segments finished at 1.18-1.20 g/cm^3 and -2200 atm (still relaxing):
  - {name: npt_300K_1atm_continued, ensemble: npt, steps: 4000, timestep_s: 2.5e-16, temperature_K: 300, pressure_Pa: 101325, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  # annealing cycle (appended):
  - {name: anneal_600K_20katm, ensemble: npt, steps: 3000, timestep_s: 2.5e-16, temperature_K: 600, pressure_Pa: 2.0265e9, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  - {name: cool_600_300K_20katm, ensemble: npt, steps: 3000, timestep_s: 2.5e-16, temperature_K: [600, 300], pressure_Pa: 2.0265e9, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  - {name: release_300K_20katm_1atm, ensemble: npt, steps: 3000, timestep_s: 2.5e-16, temperature_K: 300, pressure_Pa: [2.0265e9, 101325], tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  - {name: hold_300K_1atm_annealed, ensemble: npt, steps: 4000, timestep_s: 2.5e-16, temperature_K: 300, pressure_Pa: 101325, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  # appended after that hold ended at 1303.9 +- 13.1 kg/m^3 over its last half but still falling (1282 at its end):
  - {name: hold_300K_1atm_annealed_continued, ensemble: npt, steps: 4000, timestep_s: 2.5e-16, temperature_K: 300, pressure_Pa: 101325, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  # a second, shorter annealing cycle, appended after the first ended at 1290.0 +- 2.3 kg/m^3
  # (docs/results/md/density_2x2x2_annealed/summary.json = the run up to here, 30,000 steps);
  # started 2026-12-14 21:29, resumed and finished 2026-12-14 22:19-22:49.
  - {name: anneal2_600K_20katm, ensemble: npt, steps: 2000, timestep_s: 2.5e-16, temperature_K: 600, pressure_Pa: 2.0265e9, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  - {name: cool2_600_300K_20katm, ensemble: npt, steps: 2000, timestep_s: 2.5e-16, temperature_K: [600, 300], pressure_Pa: 2.0265e9, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  - {name: release2_300K_20katm_1atm, ensemble: npt, steps: 2000, timestep_s: 2.5e-16, temperature_K: 300, pressure_Pa: [2.0265e9, 101325], tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  - {name: hold2_300K_1atm, ensemble: npt, steps: 4000, timestep_s: 2.5e-16, temperature_K: 300, pressure_Pa: 101325, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  # appended after that hold ended at 1324.2 +- 9.0 kg/m^3 over its last half (40,000 steps) but
  # still falling (-56 kg/m^3/ps; docs/results/md/density_2x2x2_annealed/summary_after_40000_steps.json):
  - {name: hold2_300K_1atm_continued, ensemble: npt, steps: 8000, timestep_s: 2.5e-16, temperature_K: 300, pressure_Pa: 101325, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
thermo_every: 100
tail_fraction: 0.5
run:
  threads: 1
  restart_every: 2000
