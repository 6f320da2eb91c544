# `mdsph fit` on the CI smoke MD artefacts (reduced systems: the card is flagged "smoke",
# its numbers are not physical). Paths are the MD stages' default out dirs
# runs/<stage>/<config name>; point them elsewhere with --set inputs.<stage>=DIR.
name: polyimide_md_smoke
description: polyimide card fitted from the smoke MD chain (NOT physical; pipeline check only)
inputs:
  equilibrate: ../../runs/equilibrate/equilibrate_smoke
  tensile: ../../runs/tensile/tensile_smoke
  bulk: ../../runs/bulk/bulk_smoke
  conductivity: ../../runs/conductivity/conductivity_smoke
  expansion: ../../runs/expansion/expansion_smoke
density: {tail_fraction: 0.5}        # smoke traces are short
tensile:
  window: {lower: null, upper: null, trim_start: 0.0, trim_end: 0.0}
  min_points: 4
bulk:
  window: {lower: null, upper: null, trim_start: 0.05, trim_end: 0.05}
  min_points: 3
expansion:
  length: length
  temperature: temperature
  reference_temperature: null        # from the artefact (/series attr reference_temperature)
  alpha_temperature: 389.0
  min_points: 4
specific_heat: {value: 1090.0, uncertainty: null, source: "paper, Sec. 5 (1090 J/kgK); not computed by MD"}
reference_card: ../materials/polyimide_paper.json
plots: true
