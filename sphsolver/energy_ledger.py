"""The energy ledger of a run's heat equation (issue 12), shared by the thermal and the coupled
drivers: the thermal energy of the free particles E(t) = sum m_i c_i T_i against what entered
through held particles, from heat sources and, in coupled runs, through the thermoelastic
term, each booked exactly for the discrete update that made it. The balance residual
E(t) - E(0) - boundary - sources - thermoelastic is written at every output (H5MD observables
``energy/*``) and summarised; a run above ``ENERGY_TOLERANCE`` says so. Units: J (per unit depth
in 2D, per unit area in 1D)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

#: a run whose energy balance misses by more than this (relative) says so
ENERGY_TOLERANCE = 1e-9


def balance(e: float, e0: float, boundary_J: float, source_J: float, t: float,
            thermoelastic_J: float | None = None) -> dict:
    """The ledger at time ``t`` [s]: the residual relative to the largest exchange (or to
    1e-12 E(0) when nothing was exchanged)."""
    te = 0.0 if thermoelastic_J is None else thermoelastic_J
    resid = e - e0 - boundary_J - source_J - te
    scale = max(abs(boundary_J) + abs(source_J) + abs(te), 1e-12 * abs(e0), 1e-300)
    out = {"time_s": t, "thermal_energy_J": e, "boundary_energy_J": boundary_J, "source_energy_J": source_J}
    if thermoelastic_J is not None:
        out["thermoelastic_energy_J"] = te
    out.update({"residual_J": resid, "relative_residual": resid / scale})
    return out


def observables(bal: dict) -> dict:
    """The ledger as H5MD observables ``energy/<key>`` (time excluded: the frame has it)."""
    return {f"energy/{k}": v for k, v in bal.items() if k != "time_s"}


def balance_summary(h5path: Path, final: dict) -> dict:
    """The ledger's summary from the series in particles.h5 (every output, resumed or not)."""
    from .output import read_series

    _, series = read_series(h5path, "observables/energy/relative_residual")
    worst = max(float(np.max(np.abs(series))) if series.size else 0.0, abs(final["relative_residual"]))
    return {"final": final, "max_relative_residual": worst, "tolerance": ENERGY_TOLERANCE,
            "ok": bool(worst <= ENERGY_TOLERANCE)}
