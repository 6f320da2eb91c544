# A meshed part (issue 16, docs/scenes.md): an aluminium bracket plate, 60 x 40 x 6 mm with a
# 16 mm bolt hole, insulated by a 2 mm polyimide layer bonded on its top face. Hot gas
# (900 K, h ramped from 0 to 150 W/(m^2 K) over the first 10 s) heats the layer's exposed top
# face; every other face radiates to deep space (4 K). Thermal only (surface heat is solved by
# the thermal driver); ends with the VTU series (per-particle body_id / material_id).
# The meshes are written by scripts/make_bracket_mesh.py (gmsh 2.2 volume meshes in mm with
# named surfaces top, bottom, hole, sides); the lattice of mesh bodies is x = i dx from the
# origin, so the plate's top plane (z = 6 mm) is left out (exclude_upper) and the layer's
# first plane sits on it, one dx above the plate's last: the two bodies are in contact.
name: bracket_insulated
dimension: 3
resolution: {dx: 0.001, h_over_dx: 1.8}
physics: [thermal]
materials:
  aluminium: {card: ../materials/aluminium.json}
  polyimide: {card: ../materials/polyimide_paper.json}
bodies:
  - name: bracket
    material: aluminium
    mesh: {file: meshes/bracket_plate.msh, scale: 1.0e-3}
    exclude_upper: [false, false, true]
    initial_temperature: 293.0
  - name: layer
    material: polyimide
    mesh: {file: meshes/bracket_layer.msh, scale: 1.0e-3}
    initial_temperature: 293.0
surface_heat:
  - name: hot_gas
    kind: convection
    region: {body: layer, surface: top}
    heat_transfer_coefficient: [[0.0, 0.0], [10.0, 150.0]]
    ambient_temperature: 900.0
  - name: bracket_to_space
    kind: radiation
    region: {body: bracket, surface: all}
    emissivity: 0.1            # bare aluminium
    ambient_temperature: 4.0
  - name: layer_edges_to_space
    kind: radiation
    region: {body: layer, surface: sides}
    emissivity: 0.9            # polyimide
    ambient_temperature: 4.0
  - name: layer_hole_to_space
    kind: radiation
    region: {body: layer, surface: hole}
    emissivity: 0.9
    ambient_temperature: 4.0
numerics:
  laplacian: paper            # see the note above: the conservative weight solve does not converge on 3D staircase faces
time:
  end: 60.0
  dt: auto
  dt_fraction: 0.5
  outputs: [10.0, 20.0, 40.0, 60.0]
probes:
  - {name: through_thickness, kind: line, start: [0.045, 0.02, 0.0], end: [0.045, 0.02, 0.008]}
  - {name: bracket_bottom, kind: point, point: [0.045, 0.02, 0.0]}
analysis:
  plot_probes: [through_thickness]
  plot_fields: [temperature]
