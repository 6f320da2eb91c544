"""How much of a run's probe deviation from a reference is the grid-scale (odd-even) mode:
per field, the max deviation over the probe and the outputs (% of the reference's peak), the
same with the odd-even mode removed, and each run's own odd-even content (max |f - filtered f|,
% of the peak). The mode's amplitude at particle k is (D1 - D2/4)/4 with D1 = f[k-1] - 2 f[k] +
f[k+1] and D2 = f[k-2] - 2 f[k] + f[k+2]: a pattern (-1)^k a gives -4 a (-1)^k and 0, a smooth
field dx^2 f'' twice, so the filter f[k] + (D1 - D2/4)/4 removes the mode exactly and changes a
smooth field by O(dx^4 f).

    .venv/bin/python benchmarks/probe_modes.py RUN_DIR REFERENCE_DIR [--probe midline]

The filter runs over the probe's distinct particles, within each stretch of one material (an
interface is not smoothed across). docs/speed-accuracy.md reads the insulated plate with it.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sphsolver.compare_runs import _probe  # noqa: E402
from sphsolver.output import open_trajectory  # noqa: E402

SHOWN = ("temperature", "von_mises_stress", "stress_xx", "stress_yy", "stress_zz", "displacement_x")


def _segments(run: Path, probe: str) -> list[np.ndarray]:
    """Positions along the probe of its distinct particles, split where the material changes."""
    with open_trajectory(run / "particles.h5") as f:
        g = f[f"observables/probes/{probe}"]
        idx = g["indices"][...]
        mat = f["particles/all/material_id"][...]
    keep = np.flatnonzero(np.r_[True, idx[1:] != idx[:-1]])       # coarse lattices repeat a particle
    cuts = np.flatnonzero(np.diff(mat[idx[keep]]) != 0) + 1
    return [s for s in np.split(keep, cuts) if s.size >= 5]


def _filtered(v: np.ndarray, segments) -> np.ndarray:
    out = np.full_like(v, np.nan)
    for s in segments:
        w = v[..., s]
        if s.size < 5:
            continue
        c = w[..., 2:-2]
        d1 = w[..., 1:-3] - 2.0 * c + w[..., 3:-1]
        d2 = w[..., :-4] - 2.0 * c + w[..., 4:]
        out[..., s[2:-2]] = c + 0.25 * (d1 - 0.25 * d2)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run", type=Path)
    ap.add_argument("reference", type=Path)
    ap.add_argument("--probe", default="midline")
    a = ap.parse_args()
    t, run = _probe(a.run / "particles.h5", a.probe)
    tr, ref = _probe(a.reference / "particles.h5", a.probe)
    segs = _segments(a.reference, a.probe)
    rows = [(i, int(np.argmin(abs(tr - x)))) for i, x in enumerate(t) if x > 0 and np.any(np.isclose(tr, x))]
    ia, ib = [i for i, _ in rows], [j for _, j in rows]
    print(f"run {a.run} against {a.reference}, probe {a.probe}, times {[float(t[i]) for i in ia]}")
    print("| field | deviation | deviation, odd-even mode filtered | odd-even content: run | reference |")
    print("|---|---|---|---|---|")
    for name in SHOWN:
        if name not in run or name not in ref:
            continue
        A, B = run[name][ia], ref[name][ib]
        peak = float(np.max(np.abs(B)))
        fa, fb = _filtered(A, segs), _filtered(B, segs)
        pct = lambda x: f"{100 * float(np.nanmax(x)) / peak:.2f}%"  # noqa: E731
        print(f"| {name} | {pct(np.abs(A - B))} | {pct(np.abs(fa - fb))} | {pct(np.abs(A - fa))} | "
              f"{pct(np.abs(B - fb))} |")


if __name__ == "__main__":
    main()
