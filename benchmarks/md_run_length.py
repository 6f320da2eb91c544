"""Run length vs equilibrated density (issue: Trust, MD rows of docs/speed-accuracy.md).

Reads an equilibrate trace (the committed `docs/results/md/<run>/trace.json`, or a run's
`data.h5:/trace` exported the same way) and tabulates, for holds of increasing length at the
final (T, P) -- the segments from ``--hold-from`` on -- the mean and std of the density over
the last half of the hold, i.e. what `equilibrate` would have reported had the run stopped
there, with the MD steps it took (cost).

    .venv/bin/python benchmarks/md_run_length.py docs/results/md/density_2x2x2/trace.json --hold-from 3
"""
from __future__ import annotations

import argparse
import json

import numpy as np


def table(trace: dict, hold_from: int, ends_ps: list[float] | None = None) -> list[dict]:
    t = np.asarray(trace["time"]) * 1e12
    rho = np.asarray(trace["density"])
    step = np.asarray(trace["step"])
    seg = np.asarray(trace["segment"])
    hold = seg >= hold_from
    t0 = t[hold][0]
    if ends_ps is None:
        span = t[hold][-1] - t0
        ends_ps = [t0 + f * span for f in (0.33, 0.5, 0.67, 0.83, 1.0)]
    rows = []
    for te in ends_ps:
        m = hold & (t <= te + 1e-9)
        tm, r = t[m], rho[m]
        sel = tm >= tm[0] + 0.5 * (tm[-1] - tm[0])
        rows.append({"hold_ps": float(tm[-1] - t0), "total_ps": float(tm[-1]), "md_steps": int(step[m][-1]),
                     "density_kg_m3": float(r[sel].mean()), "density_std_kg_m3": float(r[sel].std()),
                     "samples": int(sel.sum())})
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("trace")
    ap.add_argument("--hold-from", type=int, required=True, help="first segment of the final hold")
    args = ap.parse_args()
    rows = table(json.load(open(args.trace)), args.hold_from)
    final = rows[-1]["density_kg_m3"]
    print("| hold at final T, P (ps) | total simulated (ps) | MD steps | density (kg/m^3) | std | vs longest |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['hold_ps']:.2f} | {r['total_ps']:.2f} | {r['md_steps']} | {r['density_kg_m3']:.1f} | "
              f"{r['density_std_kg_m3']:.1f} | {100 * (r['density_kg_m3'] / final - 1):+.1f}% |")


if __name__ == "__main__":
    main()
