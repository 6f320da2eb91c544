# Paper Sec. 4.3: thermally induced deformation of a 1 m x 1 m plate (TMC-SPH, plane strain).
# 171 x 171 particles (dp = 1/170 m = 5.88 mm, h = 1.8 dp = 10.58 mm), T0 = 274 K, left and
# right edges held at 273 K, top/bottom adiabatic, no mechanical constraint (free body);
# E 1 Pa, nu 0.3, rho 1 kg/m^3, k 1 W/mK, alpha 0.02 /K, c 1 J/kgK, beta1 = beta2 = 0.5,
# to t = 2 s. The paper's dt = 1e-5 s is the thermal limit; mechanics is stable at
# ~3e-3 s (CFL 0.3 h/c, c = sqrt(E/rho) = 1 m/s), so mechanics runs at its own CFL step
# and the heat equation is sub-cycled at half its stability limit (docs/tmc-sph.md).
name: plate2d_thermal_deformation
dimension: 2
resolution: {dx: 0.0058823529411764705, h_over_dx: 1.8}
physics: [thermal, mechanical]
materials:
  soft:
    density: 1.0
    specific_heat: 1.0
    conductivity: 1.0
    youngs_modulus: 1.0
    poisson_ratio: 0.3
    thermal_expansion: 0.02
bodies:
  - name: plate
    material: soft
    box: {lower: [0.0, 0.0], upper: [1.0, 1.0]}
    initial_temperature: 274.0
    reference_temperature: 274.0
temperature_boundaries:
  - {name: left, region: {body: plate, side: xmin}, temperature: 273.0}
  - {name: right, region: {body: plate, side: xmax}, temperature: 273.0}
time:
  end: 2.0
  dt: auto
  dt_fraction: 0.5
  outputs: [0.5, 1.0, 1.5, 1.99]
numerics:
  beta1: 0.5
  beta2: 0.5
probes:
  - {name: centreline, kind: line, start: [0.0, 0.5], end: [1.0, 0.5]}
analysis:
  reference:
    {kind: slab_series, axis: x, origin: 0.0, length: 1.0, initial_temperature: 274.0,
     boundary_temperature: 273.0, material: soft}
  plot_probes: [centreline]
  plot_fields: [temperature, constrained_thermal_stress]
