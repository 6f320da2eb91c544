"""Values that change in time: a scene's TimeSeries (a number, or a table [[t, v], ...]
interpolated linearly and held at its end values outside) as arrays, and the time-dependent
prescribed velocities of velocity_boundaries[].scale. Units: t [s]; values as configured."""
from __future__ import annotations

import numpy as np

from .kernels.boundary_flux import table_value


def series_table(value) -> tuple[np.ndarray, np.ndarray]:
    """A TimeSeries (number or [[t, v], ...]) as (times, values) arrays."""
    if isinstance(value, (int, float)):
        return np.zeros(1), np.array([float(value)])
    arr = np.asarray(value, dtype=float).reshape(-1, 2)
    return arr[:, 0].copy(), arr[:, 1].copy()


def series_value(value, t: float) -> float:
    """A TimeSeries at time t."""
    tt, vv = series_table(value)
    return float(table_value(tt, vv, tt.shape[0], float(t)))


class VelocitySchedule:
    """Time-dependent prescribed velocities: v(t) = f(t) v0 on each boundary's particles and
    components (``velocity_boundaries[].scale``), applied in config order (a later boundary wins
    where they overlap, as for constant velocities)."""

    def __init__(self, items):
        self.items = []
        for idx, comps, scale in items:
            tt, vv = series_table(scale)
            for d, comp in enumerate(comps):
                if comp is not None:
                    self.items.append((np.asarray(idx, dtype=np.int64), d, float(comp), tt, vv))

    def apply(self, v_fixed: np.ndarray, t: float) -> None:
        """Set the prescribed components of ``v_fixed`` [m/s] ((N, >= dim)) to their values at t."""
        for idx, d, comp, tt, vv in self.items:
            v_fixed[idx, d] = comp * float(table_value(tt, vv, tt.shape[0], float(t)))
