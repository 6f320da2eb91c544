# Paper Sec. 5 (insulation study), bare plate: 0.5 m x 0.125 m aluminium, left edge held at
# 500 K, right edge at 50 K, top/bottom adiabatic; E 68.3 GPa, nu 0.34, yield 30 MPa
# (elastic-perfectly plastic), alpha 23.5e-6 /K, c 916.3 J/kgK, from the aluminium card
# (physical rho 2689.008, k 238.005), mass-scaled x100 as in the paper (rho 268,900.8,
# k 23,800.5 W/mK: same diffusivity). T0 = 404 K (unstated in the paper; its 480 MPa hot
# end under 3K alpha (T - T0) implies it; docs/insulation.md). Resolution dx = 5 mm from
# the convergence check in docs/insulation.md. Default settings: quasi-static mechanics
# (time.mechanics: auto; docs/speed-accuracy.md); with time.mechanics=dynamic the explicit solver
# with inertia scaling x1e4 (docs/insulation.md measures every lever against the paper's scheme).
name: aluminium_plate
dimension: 2
resolution: {dx: 0.005, h_over_dx: 1.8}
physics: [thermal, mechanical]
materials:
  aluminium: {card: ../materials/aluminium.json, model: elastic_plastic}
bodies:
  - name: aluminium
    material: aluminium
    box: {lower: [0.0, 0.0], upper: [0.5, 0.125]}
    initial_temperature: 404.0
    reference_temperature: 404.0
temperature_boundaries:
  - {name: hot, region: {body: aluminium, side: xmin}, temperature: 500.0}
  - {name: cold, region: {body: aluminium, side: xmax}, temperature: 50.0}
time:
  end: 50.0
  dt: auto
  dt_fraction: 0.2            # the heat step (0.5 before 2026-12-22): at 0.5 the temperature 2 cells from the hot face
                               # is 0.4 K off, 0.38 MPa (1.1 % of its peak) in sigma_yy there (docs/speed-accuracy.md)
  outputs: [5.0, 10.0, 25.0, 50.0]
  mechanics: auto              # quasi-static here (loading/transit ~1e5): equilibrium per thermal macro-step (docs/speed-accuracy.md)
numerics:
  mass_scaling: 100.0          # the paper's: rho x100, k x100 for the aluminium
  inertia_scaling: 1.0e4       # fast lever: mechanics-only mass scaling, wave speed 504 -> 5 m/s (docs/insulation.md)
  damping: 0.0                 # dynamic relaxation (damping > 0) lags the quasi-static path: see docs/insulation.md
  beta1: 0.5
  beta2: 0.5
  quasi_static:
    residual_tolerance: 7.0e-4   # (default 1e-3) with dt_fraction 0.2: every midline stress component within 0.72 % of its
                                 # own peak against a converged reference, 18.4k relaxation steps (docs/speed-accuracy.md)
probes:
  - {name: midline, kind: line, start: [0.0, 0.0625], end: [0.5, 0.0625]}
analysis:
  plot_probes: [midline]
  plot_fields: [temperature, constrained_thermal_stress, thermal_strain]
