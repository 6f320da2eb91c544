"""Compare a ``simulate`` run (SPH, ``particles.h5``) with an ``fdm`` run (``data.h5``).

``fdm_profile(fdm_dir, t)`` returns the FDM nodes and temperatures at output time ``t``;
``max_midline_difference(sim_dir, probe, fdm_dir, times)`` interpolates (linearly) the FDM
profile onto the x coordinates of a probe's particles and returns max |T_SPH - T_FDM| per
time. The probe's x are the particles' positions in the first stored frame (t = 0): the
FDM is written in the reference (undeformed) coordinates, as the paper plots its particles
"at their initial positions". ``x_offset`` [m] is the SPH x of the FDM's x = 0.
Errors (missing runs, wrong kind, a time that neither run stored, a probe the run lacks,
probe particles outside the bar) raise :class:`~mdsph.errors.ArtefactError` with one message.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import h5py
import numpy as np

from mdsph.artefacts import read_artefact
from mdsph.errors import ArtefactError

#: two stored times match when they differ by less than this fraction of max(1 s, t)
TIME_MATCH = 1e-9


def _time_index(stored: np.ndarray, t: float, where: str) -> int:
    stored = np.asarray(stored, dtype=float)
    if stored.size == 0:
        raise ArtefactError(f"{where}: no stored times")
    j = int(np.argmin(np.abs(stored - t)))
    if abs(stored[j] - t) > TIME_MATCH * max(1.0, abs(t)):
        raise ArtefactError(f"{where}: no output at t = {t:g} s (stored: "
                            f"{', '.join(f'{s:g}' for s in stored)})")
    return j


def _open(path: Path, kind: str):
    try:
        return h5py.File(path, "r")
    except (OSError, FileNotFoundError) as exc:
        raise ArtefactError(f"{path}: cannot open the {kind} data ({exc})") from None


def fdm_profile(fdm_dir: Path | str, t: float) -> tuple[np.ndarray, np.ndarray]:
    """``(x [m], T [K])`` of the FDM run in ``fdm_dir`` at its output time ``t`` [s]."""
    fdm_dir = Path(fdm_dir)
    read_artefact(fdm_dir, "mdsph.fdm")
    path = fdm_dir / "data.h5"
    with _open(path, "FDM") as f:
        j = _time_index(f["time"][...], float(t), str(path))
        return f["x"][...].astype(float), f["temperature"][j].astype(float)


def probe_temperature(sim_dir: Path | str, probe: str, t: float,
                      axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``(x [m], T [K])`` of probe ``probe`` of the simulate run in ``sim_dir`` at time ``t``;
    x is coordinate ``axis`` of the probe particles' initial (reference) positions."""
    sim_dir = Path(sim_dir)
    read_artefact(sim_dir, "mdsph.simulate")
    path = sim_dir / "particles.h5"
    with _open(path, "SPH") as f:
        key = f"observables/probes/{probe}"
        if key not in f:
            have = sorted(f["observables/probes"]) if "observables/probes" in f else []
            raise ArtefactError(f"{path}: no probe '{probe}' (have: {', '.join(have) or 'none'})")
        grp = f[key]
        idx = grp["indices"][...]
        j = _time_index(grp["temperature/time"][...], float(t), f"{path} probe '{probe}'")
        T = grp["temperature/value"][j].astype(float)
        part = f["particles/all"]
        x0 = part["initial_position"][()] if "initial_position" in part else part["position/value"][0]
        x = x0[:, axis][idx].astype(float)
    return x, T


def max_midline_difference(sim_dir: Path | str, probe: str, fdm_dir: Path | str,
                           times: Sequence[float], *, x_offset: float = 0.0,
                           axis: int = 0) -> dict[float, float]:
    """``{t: max_i |T_SPH(x_i, t) - T_FDM(x_i - x_offset, t)|}`` [K] over the probe particles,
    the FDM profile linearly interpolated between its nodes."""
    out: dict[float, float] = {}
    for t in times:
        xs, Ts = probe_temperature(sim_dir, probe, t, axis)
        xf, Tf = fdm_profile(fdm_dir, t)
        xr = xs - x_offset
        tol = 1e-9 * (xf[-1] - xf[0])
        if xr.min() < xf[0] - tol or xr.max() > xf[-1] + tol:
            raise ArtefactError(f"{sim_dir}: probe '{probe}' spans x = {xs.min():g}..{xs.max():g} m, outside "
                                f"the FDM bar {xf[0] + x_offset:g}..{xf[-1] + x_offset:g} m (check x_offset)")
        out[float(t)] = float(np.max(np.abs(Ts - np.interp(xr, xf, Tf))))
    return out
