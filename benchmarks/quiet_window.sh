#!/usr/bin/env bash
# One quiet-machine benchmark window: pause the background MD runs (their process groups are
# listed in /work/md_pgid or $MDSPH_MD_PGID_FILE), run the speed benchmarks of issue 15 one
# after the other, and resume the MD runs whatever happens. Results: runs/bench/quiet/*.json|log.
#   bash benchmarks/quiet_window.sh [thermal] [plates] [threads]
set -uo pipefail
cd "$(dirname "$0")/.."
pgids=$(cat "${MDSPH_MD_PGID_FILE:-/work/md_pgid}" 2>/dev/null || true)
resume() { for g in $pgids; do kill -CONT -- "-$g" 2>/dev/null; done; }
trap resume EXIT INT TERM
for g in $pgids; do kill -STOP -- "-$g" 2>/dev/null; done
out=runs/bench/quiet; mkdir -p "$out"
what=("$@"); [ ${#what[@]} -gt 0 ] || what=(thermal plates threads)
for w in "${what[@]}"; do
  echo "== $w $(date -u +%FT%TZ) load: $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$out/log"
  case $w in
    thermal) .venv/bin/python benchmarks/thermal_plate.py --whole-process --repeats 3 \
               --json "$out/thermal_plate.json" 2>&1 | tee -a "$out/log" ;;
    plates)  .venv/bin/python benchmarks/plates_whole_process.py --repeats 3 --out runs/bench/plates 2>&1 | tee -a "$out/log" ;;
    threads) .venv/bin/python benchmarks/threads_contention.py --repeats 3 --set time.end=10 \
               --set "time.outputs=[5.0]" 2>&1 | tee -a "$out/log" ;;
  esac
done
