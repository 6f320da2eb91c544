#!/usr/bin/env bash
# Run the reduced production MD stages (docs/results/md/README.md, "Reduced production
# protocol") one after the other, each on one OpenMP thread, resuming from its newest
# checkpoint when re-run. Usage: scripts/md_production.sh tensile bulk  (default: all four).
# Logs go to runs/STAGE_dense.log. Run two chains side by side to use both cores.
set -euo pipefail
cd "$(dirname "$0")/.."
stages=("$@")
[ ${#stages[@]} -gt 0 ] || stages=(tensile bulk conductivity expansion)
for s in "${stages[@]}"; do
  echo "[$(date -u +%FT%TZ)] start $s" >> "runs/${s}_dense.log"
  OMP_NUM_THREADS=1 .venv/bin/mdsph "$s" "configs/md/${s}_dense.yaml" --quiet >> "runs/${s}_dense.log" 2>&1
  echo "[$(date -u +%FT%TZ)] done $s" >> "runs/${s}_dense.log"
done
