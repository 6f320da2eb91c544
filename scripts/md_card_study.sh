#!/usr/bin/env bash
# After the production MD runs (scripts/md_production.sh): the MD card and its insulation study
# (issue 14 items 5 and 6; docs/fit.md, docs/insulation.md). Every command resumes or refuses to
# overwrite a finished run; --force redoes a step. Outputs under runs/; the card is copied to
# configs/materials/polyimide_md.json (committed).
#   scripts/md_card_study.sh [--force]
set -euo pipefail
cd "$(dirname "$0")/.."
f=("$@")
m=.venv/bin/mdsph
$m fit configs/fit/polyimide_dense.yaml --out runs/fit/polyimide_md --quiet "${f[@]}"
cp runs/fit/polyimide_md/card.json configs/materials/polyimide_md.json
$m card-uncertainty configs/reports/card_uncertainty.yaml --out runs/card_uncertainty --quiet "${f[@]}"
# the SPH study: bare plate, insulated plate with each card, the FDM references, one report per card
$m simulate configs/sph/aluminium_plate.yaml --out runs/insulation/aluminium_plate --quiet "${f[@]}"
for card in paper md; do
  $m simulate configs/sph/aluminium_polyimide_plate.yaml --out "runs/insulation/insulated_$card" --quiet \
     --set "materials.polyimide.card=configs/materials/polyimide_$card.json" "${f[@]}"
done
$m fdm configs/fdm/aluminium_bar_fine.yaml --out runs/insulation/fdm_aluminium_bar_fine --quiet "${f[@]}"
for card in paper md; do
  $m fdm configs/fdm/aluminium_polyimide_bar_fine.yaml --out "runs/insulation/fdm_insulated_$card" --quiet \
     --set "layers.0.material.card=configs/materials/polyimide_$card.json" "${f[@]}"
  $m insulation-report configs/reports/insulation.yaml --out "runs/insulation/report_$card" --quiet \
     --set "insulated=runs/insulation/insulated_$card" \
     --set "fdm_insulated=runs/insulation/fdm_insulated_$card" "${f[@]}"
done
