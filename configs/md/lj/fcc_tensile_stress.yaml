# LJ (argon) fcc crystal at T -> 0 under uniaxial stress along [100]: x deformed at 2e9 /s,
# y and z held at 0 Pa by a Berendsen barostat (the Nose-Hoover barostat mass (N+1) kB T pdamp^2
# vanishes at 0.01 K). Reference: the static lattice sums of tests/support/ljref.py, with
# eps_yy = eps_zz solving sigma_yy = 0 at each eps_xx; E = (C11 - C12)(C11 + 2 C12)/(C11 + C12),
# nu = C12/(C11 + C12). The Berendsen lag of the lateral box, ~ nu * rate * tau with
# tau = 3 pdamp modulus/(C11 + C12) ~ 50 fs, is 4e-5 in strain here.
name: lj_fcc_tensile_stress
smoke: true
input: ../../../runs/equilibrate/fcc_equilibrate
seeds: [1, 2]
temperature_K: 0.01
strain_rate_per_s: 2.0e9
steps: 2000
timestep_s: 1.0e-14
thermo_every: 20
mode: uniaxial_stress
lateral: {kind: berendsen, pressure_Pa: 0.0, pdamp_s: 5.0e-14, modulus_Pa: 1.5e9}
small_strain_max: 0.01
run: {threads: 1}
