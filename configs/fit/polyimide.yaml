# `mdsph fit` on the full-scale MD runs of the paper's protocol (8 seeds, 202,752 atoms).
# Paths are the MD stages' default out dirs runs/<stage>/<config name>; override with
# --set inputs.<stage>=DIR. Fit windows follow the paper (Sec. 2):
#  - tensile: the whole 0..5 % strain range, quadratic sigma = a eps^2 + b eps + c (Eq. 5);
#  - bulk: linear p_r(dV/V) "except for the endpoints": 5 % of the points dropped at each end;
#  - expansion: quadratic L(T) over all temperatures, alpha quoted at 389 K with T0 = 300 K
#    (the T at which the paper's L(T) gives its 4.723e-5 /K; docs/fit.md).
name: polyimide_md
description: superelastic polyimide, fitted by mdsph fit from the full-scale ReaxFF MD runs
inputs:
  equilibrate: ../../runs/equilibrate/polyimide
  tensile: ../../runs/tensile/polyimide
  bulk: ../../runs/bulk/polyimide
  conductivity: ../../runs/conductivity/polyimide
  expansion: ../../runs/expansion/polyimide
density: {tail_fraction: 0.2}
tensile:
  window: {lower: 0.0, upper: 0.05, trim_start: 0.0, trim_end: 0.0}
  min_points: 6
bulk:
  window: {lower: 0.0, upper: 0.025, trim_start: 0.05, trim_end: 0.05}
  min_points: 6
expansion:
  length: length
  temperature: temperature
  reference_temperature: 300.0
  alpha_temperature: 389.0
  min_points: 4
specific_heat: {value: 1090.0, uncertainty: null, source: "paper, Sec. 5 (1090 J/kgK); not computed by MD"}
reference_card: ../materials/polyimide_paper.json
plots: true
