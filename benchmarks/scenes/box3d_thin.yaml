# Issue 12 known limit: the conservative operator on a thin 3D box (20 x 20 x 6 mm aluminium,
# held bottom face). Run with resolution.dx 0.002 and 0.001 and read results.operator_build_s,
# heat_consistency_residual, correction_fallbacks (docs/benchmarks.md).
name: box3d
dimension: 3
resolution: {dx: 0.002, h_over_dx: 1.8}
physics: [thermal]
materials:
  aluminium: {card: ../../configs/materials/aluminium.json}
bodies:
  - {name: plate, material: aluminium, box: {lower: [0, 0, 0], upper: [0.02, 0.02, 0.006]}, initial_temperature: 293.0}
temperature_boundaries:
  - {name: hot, region: {body: plate, side: zmin}, temperature: 400.0}
time: {end: 0.01, dt: auto, dt_fraction: 0.5, outputs: [0.01]}
