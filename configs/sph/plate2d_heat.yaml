# Paper Sec. 4.2: transient heat transfer in a 2 m x 0.5 m plate, 201 x 51 particles
# (dx 0.01 m, support radius h 0.018 m), rho 2000 kg/m^3, c 106 J/kgK, k 100 W/mK,
# E 50 GPa, nu 0.3, alpha 1e-5 /K, T0 375 K, x-ends held at 273 K, top/bottom adiabatic
# (free edges). Thermal stress -3K alpha (T - T0) is written as a derived field (thermal
# physics only, as in the paper's Fig. 8); see docs/paper-deviations.md for the paper's
# printed stress formula.
name: plate2d_heat
dimension: 2
resolution: {dx: 0.01, h: 0.018}
materials:
  plate:
    density: 2000.0
    specific_heat: 106.0
    conductivity: 100.0
    youngs_modulus: 50.0e9
    poisson_ratio: 0.3
    thermal_expansion: 1.0e-5
bodies:
  - name: plate
    material: plate
    box: {lower: [0.0, 0.0], upper: [2.0, 0.5]}
    initial_temperature: 375.0
temperature_boundaries:
  - {name: left, region: {body: plate, side: xmin}, temperature: 273.0}
  - {name: right, region: {body: plate, side: xmax}, temperature: 273.0}
time:
  end: 500.0
  dt: auto
  # 0.9 of the exact forward-Euler limit (the solver's default is 0.5): the midline error
  # against the series is 0.09 K at 10 s and 0.009 K at 100 s (docs/speed-accuracy.md, "Explicit
  # time step"), against 1.3 K for LAMMPS at 0.97 of its own limit; 7,230 steps instead of 13,009
  dt_fraction: 0.9
  outputs: [10.0, 100.0, 300.0, 500.0]
probes:
  - {name: midline, kind: line, start: [0.0, 0.25], end: [2.0, 0.25]}
  - {name: bottom_edge, kind: line, start: [0.0, 0.0], end: [2.0, 0.0]}
analysis:
  reference:
    {kind: slab_series, axis: x, origin: 0.0, length: 2.0, initial_temperature: 375.0,
     boundary_temperature: 273.0, material: plate}
  plot_probes: [midline, bottom_edge]
  plot_fields: [temperature, constrained_thermal_stress]
