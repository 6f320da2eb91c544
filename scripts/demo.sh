#!/usr/bin/env bash
# The main job (`make demo`): the default demo pipeline end to end. Outputs under runs/demo/.
# Each step is an ordinary `mdsph` command; rerunning overwrites the demo outputs (--force).
set -euo pipefail
cd "$(dirname "$0")/.."
M=.venv/bin/mdsph
OUT=${MDSPH_DEMO_OUT:-runs/demo}
Q=${MDSPH_DEMO_QUIET:+--quiet}
step() { echo; echo "=== $*"; }

# --- continuum validation scenes of the paper (Sec. 4.1, 4.2) --------------------------
step "1D rod, paper Sec. 4.1 (SPH vs analytical series)"
$M simulate configs/sph/rod1d_heat.yaml --out "$OUT/rod1d_heat" --force $Q
step "2D plate, paper Sec. 4.2 (temperature and thermal stress vs analytical)"
$M simulate configs/sph/plate2d_heat.yaml --out "$OUT/plate2d_heat" --force $Q
step "2D plate, implicit Crank-Nicolson"
$M simulate configs/sph/plate2d_heat.yaml --out "$OUT/plate2d_heat_implicit" --force $Q \
   --set time.integrator=implicit

# --- MD smoke chain (paper Sec. 2 at 396 atoms; numbers not physical) -> fit -> card -------
# Into $OUT/md/<stage>; each later stage reads the equilibrated state given as an absolute path.
case "$OUT" in /*) MD="$OUT/md" ;; *) MD="$PWD/$OUT/md" ;; esac
step "MD smoke: equilibrate"
$M equilibrate configs/md/equilibrate_smoke.yaml --out "$MD/equilibrate" --force $Q
for stage in tensile bulk conductivity expansion; do
  step "MD smoke: $stage"
  $M $stage configs/md/${stage}_smoke.yaml --out "$MD/$stage" --force $Q --set input="$MD/equilibrate"
done
step "fit: MD artefacts -> material card"
$M fit configs/fit/smoke.yaml --out "$OUT/fit_smoke" --force $Q \
   --set inputs.equilibrate="$MD/equilibrate" --set inputs.tensile="$MD/tensile" --set inputs.bulk="$MD/bulk" \
   --set inputs.conductivity="$MD/conductivity" --set inputs.expansion="$MD/expansion"
step "the MD-derived (smoke) card in an SPH scene: the rod with the card's rho, c, k"
$M simulate configs/sph/rod1d_heat.yaml --out "$OUT/rod_with_md_card" --force $Q \
   --set materials.rod.card="$PWD/$OUT/fit_smoke/card.json" --set materials.rod.density=null \
   --set materials.rod.specific_heat=null --set materials.rod.conductivity=null \
   --set analysis.reference=null --set time.end=50 --set 'time.outputs=[10.0, 50.0]'

# --- TMC-SPH: the paper's thermal-deformation scene (Sec. 4.3), reduced resolution -------
step "thermally induced deformation, 81 x 81 particles (paper: 171 x 171)"
$M simulate configs/sph/plate2d_thermal_deformation.yaml --out "$OUT/thermal_deformation" --force $Q \
   --set resolution.dx=0.0125

# --- the paper's application (Sec. 5), reduced: coarser plates, FDM references, report ----
step "insulation study: bare aluminium plate (dx 10 mm)"
$M simulate configs/sph/aluminium_plate.yaml --out "$OUT/insulation/aluminium_plate" --force $Q \
   --set resolution.dx=0.01
step "insulation study: polyimide-insulated plate (dx 5 mm)"
$M simulate configs/sph/aluminium_polyimide_plate.yaml --out "$OUT/insulation/aluminium_polyimide_plate" \
   --force $Q --set resolution.dx=0.005
for f in aluminium_bar_fine aluminium_polyimide_bar_fine; do
  step "FDM reference: $f"
  $M fdm configs/fdm/$f.yaml --out "$OUT/insulation/fdm_$f" --force $Q
done
step "insulation report (markdown + PNGs)"
$M insulation-report configs/reports/insulation.yaml --out "$OUT/insulation/report" --force $Q \
   --set bare="$OUT/insulation/aluminium_plate" --set insulated="$OUT/insulation/aluminium_polyimide_plate" \
   --set fdm_bare="$OUT/insulation/fdm_aluminium_bar_fine" \
   --set fdm_insulated="$OUT/insulation/fdm_aluminium_polyimide_bar_fine"
echo "report: $OUT/insulation/report/report.md"

echo
echo "demo finished: outputs in $OUT/ (open the .pvd files in ParaView; plots in */plots/)"
