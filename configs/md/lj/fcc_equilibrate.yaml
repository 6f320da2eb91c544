# LJ (argon) fcc crystal at T -> 0: box relaxed to zero pressure by CG + box/relax, then a few
# NVE steps at 0.01 K. Reference for tensile/bulk: static lattice sums (tests/support/ljref.py).
name: lj_fcc
smoke: true
structure: {kind: fcc, cells: [4, 4, 4], reduced_density: 1.05}
force_field: {kind: lj, cutoff_sigma: 2.5}
minimize: {etol: 0.0, ftol_N: 1.0e-16, maxiter: 2000, maxeval: 20000, box_relax_pressure_Pa: 0.0}
segments:
  - {name: nve_0K, ensemble: nve, steps: 20, timestep_s: 1.0e-14, temperature_K: 0.01}
thermo_every: 10
tail_fraction: 1.0
run: {threads: 1, restart_every: 0}
