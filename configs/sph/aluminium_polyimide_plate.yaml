# Paper Sec. 5 (insulation study), insulated plate: as aluminium_plate.yaml but the first
# 0.05 m is superelastic polyimide from a material card (default the paper's card; select our
# MD-derived card with --set materials.polyimide.card=runs/fit/.../card.json), solved
# thermally only as the paper does. The polyimide is not mass-scaled (mass scaling applies
# to mechanical bodies). T0 = 404 K as for the bare plate. Resolution (docs/insulation.md): the
# aluminium at dx = 2.5 mm, the thermal-only polyimide on its own 0.625 mm lattice.
name: aluminium_polyimide_plate
dimension: 2
resolution: {dx: 0.0025, h_over_dx: 1.8}
physics: [thermal, mechanical]
materials:
  aluminium: {card: ../materials/aluminium.json, model: elastic_plastic}
  polyimide: {card: ../materials/polyimide_paper.json}
bodies:
  - name: polyimide
    material: polyimide
    box: {lower: [0.0, 0.0], upper: [0.05, 0.125]}
    exclude_upper: [true, false]
    dx: 0.000625                 # own, finer lattice (thermal-only body): resolves the 1 mm diffusion length at the 500 K face
    initial_temperature: 404.0
    reference_temperature: 404.0
    physics: [thermal]
  - name: aluminium
    material: aluminium
    box: {lower: [0.05, 0.0], upper: [0.5, 0.125]}
    initial_temperature: 404.0
    reference_temperature: 404.0
temperature_boundaries:
  - {name: hot, region: {body: polyimide, side: xmin}, temperature: 500.0}
  - {name: cold, region: {body: aluminium, side: xmax}, temperature: 50.0}
time:
  end: 50.0
  dt: auto
  dt_fraction: 0.5
  outputs: [5.0, 10.0, 25.0, 50.0]
  mechanics: auto              # quasi-static here (loading/transit ~1e5): equilibrium per thermal macro-step (docs/speed-accuracy.md)
numerics:
  mass_scaling: 100.0          # the paper's: rho x100, k x100 for the aluminium
  inertia_scaling: 1.0e4       # fast lever: mechanics-only mass scaling, wave speed 504 -> 5 m/s (docs/insulation.md)
  damping: 0.0                 # dynamic relaxation (damping > 0) lags the quasi-static path: see docs/insulation.md
  beta1: 0.5
  beta2: 0.5
  skin: 0.05                   # (default 0.1 h) the relaxation's neighbour list at h + 0.05 h: at 0.1 h the cold
                               # face's 1 % contraction brings the 2 dx pairs into the list (12 slots instead of 8,
                               # none inside h): 15 % of the run (docs/speed-accuracy.md)
  quasi_static:
    temperature_increment: 2.0   # (default 10 K) the plastic path in 2 K load increments, equilibrium to a residual
    residual_tolerance: 3.0e-4   # of 3e-4 (default 1e-3): against a converged reference (dT 2 K, tol 1e-4, heat step
                                 # 0.05) every midline field within 0.68 % of its own peak (sigma_xx; von Mises 0.19 %),
                                 # 55k relaxation steps; dT 5 K / tol 1e-3 (the setting before): sigma_xx 2.6 % in 29k
                                 # (docs/speed-accuracy.md)
probes:
  - {name: midline, kind: line, start: [0.0, 0.0625], end: [0.5, 0.0625]}
  - {name: interface_aluminium, kind: point, point: [0.05, 0.0625]}
analysis:
  plot_probes: [midline]
  plot_fields: [temperature, constrained_thermal_stress, thermal_strain]
