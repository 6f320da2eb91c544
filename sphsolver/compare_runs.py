"""Probe-field deviations of one run from a reference run (quasi-static vs dynamic mechanics):
max over a probe's particles of |field - field_ref| at each common output time, and the
same divided by the reference's peak |field_ref| over the probe and all those times."""
from __future__ import annotations

from pathlib import Path

import numpy as np

FIELDS = {"temperature": None, "constrained_thermal_stress": None, "von_mises_stress": None,
          "stress_xx": ("stress", 0), "stress_yy": ("stress", 1), "stress_zz": ("stress", 2),
          "stress_xy": ("stress", 3), "displacement_x": ("displacement", 0)}
#: stress columns are in output.STRESS_COMPONENTS order (VTK's; 2D: xx yy zz xy)


def _probe(h5: Path, probe: str) -> tuple[np.ndarray, dict]:
    from .output import open_trajectory

    with open_trajectory(h5) as f:
        g = f[f"observables/probes/{probe}"]
        t = g["temperature/time"][...]
        data = {}
        for name, spec in FIELDS.items():
            src, col = (name, None) if spec is None else spec
            if src not in g:
                continue
            v = g[f"{src}/value"][...]
            if col is not None:
                if v.ndim < 3 or v.shape[-1] <= col:
                    continue
                v = v[..., col]
            data[name] = v
    return t, data


def probe_deviation(run: Path, ref: Path, probe: str = "midline", times: list[float] | None = None) -> dict:
    """{field: {"max_abs": ..., "peak_ref": ..., "relative_to_peak": ..., "by_time": [...]}}"""
    t, a = _probe(Path(run) / "particles.h5", probe)
    tr, b = _probe(Path(ref) / "particles.h5", probe)
    common = [x for x in t if x > 0 and np.any(np.isclose(tr, x)) and (times is None or
                                                                       np.any(np.isclose(times, x)))]
    out = {}
    for name in a:
        if name not in b:
            continue
        rows = [(int(np.argmin(abs(t - x))), int(np.argmin(abs(tr - x)))) for x in common]
        if not rows:
            continue
        peak = max(float(np.max(np.abs(b[name][j]))) for _, j in rows)
        by_time = [float(np.max(np.abs(a[name][i] - b[name][j]))) for i, j in rows]
        worst = max(by_time)
        out[name] = {"max_abs": worst, "peak_ref": peak,
                     "relative_to_peak": worst / peak if peak > 0 else 0.0,
                     "by_time": dict(zip([float(x) for x in common], by_time))}
    return out
