# Issue 14 item 6 (docs/insulation.md, "The card's uncertainty in the insulation study"): the
# polyimide card's uncertainties carried to the insulated plate's headline results on the
# refined 1D FDM bar (the SPH midline follows it to ~0.1 K). The MD card against the paper's.
name: card_uncertainty
fdm: ../fdm/aluminium_polyimide_bar_fine.yaml
layer: polyimide
cards:
  - {label: md, card: ../materials/polyimide_md.json}
  - {label: paper, card: ../materials/polyimide_paper.json}
depths: [0.0005, 0.001, 0.002]     # m from the 500 K face: the polyimide's diffusion length is ~1-3 mm in 5-50 s
samples: 200
seed: 1
sample_dt: 0.01                   # Monte Carlo solves at 10x the reference step (centre difference reported)
