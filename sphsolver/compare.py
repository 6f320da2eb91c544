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

import numpy as np

from mdsph.artefacts import read_artefact
from mdsph.errors import ArtefactError

from .output import open_trajectory as _open
from .output import output_index as _time_index
from .output import read_probe_field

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
    return read_probe_field(sim_dir / "particles.h5", probe, "temperature", t, axis)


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
