# One polyimide unit (396 atoms) through the same schedule as equilibrate_density_2x2x2.yaml
# (13,000 steps at 0.25 fs): the dense small state for the MD speed-accuracy rows (atom count:
# 396 vs 3,168 atoms in tensile/bulk, docs/speed-accuracy.md). ~3-5 min on one core.
name: polyimide_1x1x1_density
smoke: false
structure:
  kind: polyimide
  repeat_units: 3
  replicate: [1, 1, 1]
  initial_density_kg_m3: 400
force_field:
  kind: reaxff
  safezone: 4.0     # the box shrinks ~4x in volume under 30 katm: list memory must grow with it
  mincap: 400
minimize:
  maxiter: 200
  maxeval: 2000
segments:
  - {name: nvt_500K, ensemble: nvt, steps: 1000, timestep_s: 2.5e-16, temperature_K: 500, tdamp_s: 2.5e-14}
  - {name: compress_500K_30katm, ensemble: npt, steps: 4000, timestep_s: 2.5e-16, temperature_K: 500, pressure_Pa: 3.03975e9, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  - {name: release_ramp_300K_1atm, ensemble: npt, steps: 2000, timestep_s: 2.5e-16, temperature_K: [500, 300], pressure_Pa: [3.03975e9, 101325], tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  - {name: npt_300K_1atm, ensemble: npt, steps: 2000, timestep_s: 2.5e-16, temperature_K: 300, pressure_Pa: 101325, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
  - {name: npt_300K_1atm_continued, ensemble: npt, steps: 4000, timestep_s: 2.5e-16, temperature_K: 300, pressure_Pa: 101325, tdamp_s: 2.5e-14, pdamp_s: 2.5e-13}
thermo_every: 100
tail_fraction: 0.5
run:
  threads: 1
  restart_every: 2000
