# `mdsph fit` on the reduced production runs at 3,168 atoms (docs/results/md/README.md, "Reduced
# production protocol"): every stage started from the committed dense state
# docs/results/md/dense_2x2x2_cycle2 (fit checks that they all descend from it). Writes the card
# that is committed as configs/materials/polyimide_md.json, compared with the paper's table.
name: polyimide_md
description: superelastic polyimide, fitted by mdsph fit from reduced ReaxFF production runs (3,168 atoms, 0.25 fs)
inputs:
  equilibrate: ../../docs/results/md/dense_2x2x2_cycle2
  tensile: ../../runs/tensile/tensile_dense_5pct   # 5 % uniaxial stress (2026-12-21, second run; the 3 % run: tensile_dense)
  bulk: ../../runs/bulk/bulk_dense_5pct        # +5 % volume (2026-12-21, second run; the +2.5 % run: bulk_dense)
  conductivity: ../../runs/conductivity/conductivity_dense
  expansion: ../../runs/expansion/expansion_dense_500K   # 300-500 K, T0 among the targets (2026-12-21, third session; the 300-400 K run: expansion_dense)
density: {tail_fraction: 0.5}          # the last half of cycle 2: the density trend is flat there (README)
tensile:
  window: {lower: 0.0, upper: 0.05, trim_start: 0.0, trim_end: 0.0}    # the whole 0-5 % run (as the paper's 0-5 %)
  degree: 1        # a line: the stress noise (0.45 GPa per row) dominates, and the quadratic's b has ~4x the error
  min_points: 6
bulk:
  window: {lower: 0.0, upper: 0.05, trim_start: 0.05, trim_end: 0.05}     # the whole +5 % run, endpoints trimmed as the paper
  min_points: 6
expansion:
  length: length
  temperature: temperature
  reference_temperature: 300.0
  alpha_temperature: 389.0
  degree: 2        # the paper's quadratic: over 300-500 K the curvature is resolved (a = 2.8 standard errors; weighted line chi^2/dof 4.0, p 0.02; quadratic 0.05)
  min_points: 4
specific_heat: {value: 1090.0, uncertainty: null, source: "paper, Sec. 5 (1090 J/kgK); not computed by MD"}
reference_card: ../materials/polyimide_paper.json
# a property whose fit is unphysical is left out and named in the card's flags instead of failing
# the fit (the first 3 % / +2.5 % runs did not resolve E, K, nu; the 5 % / +5 % runs do, and
# nothing is omitted from the card of 2026-12-21 18:45 UTC: docs/results/md/README.md)
omit_unphysical: [youngs_modulus, bulk_modulus, poisson_ratio, thermal_expansion]
plots: true
