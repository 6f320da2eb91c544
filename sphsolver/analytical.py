"""Closed-form references used to validate the solvers.

``slab_series``: the paper's Eq. (Analytical_soln_1D/2D_heat_transfer). A slab 0 <= x <= L
initially at T0 with both faces held at T_B from t = 0:

    T(x, t) = T_B + 4 (T0 - T_B)/pi * sum_n 1/(2n+1) exp(-D (2n+1)^2 pi^2 t / L^2)
                                         * sin((2n+1) pi x / L),     D = k/(rho c)

The paper prints the series without the leading T_B (it gives T - T_B); we add it.
"""
from __future__ import annotations

import numpy as np


def slab_series(x, t: float, length: float, t_initial: float, t_boundary: float,
                diffusivity: float, n_terms: int | None = None) -> np.ndarray:
    """Temperature [K] of the cooling/heating slab at positions ``x`` [m] and time ``t`` [s]."""
    x = np.asarray(x, dtype=float)
    if t <= 0.0:
        out = np.full_like(x, t_initial)
        out[(x <= 0.0) | (x >= length)] = t_boundary
        return out
    if n_terms is None:
        # terms until exp(-D (2n+1)^2 pi^2 t/L^2) < 1e-17
        tau = diffusivity * np.pi ** 2 * t / length ** 2
        n_terms = int(np.ceil(0.5 * (np.sqrt(40.0 / tau) - 1.0))) + 2
        n_terms = min(max(n_terms, 50), 200000)
    n = np.arange(n_terms)
    m = 2 * n + 1
    decay = np.exp(-diffusivity * m ** 2 * np.pi ** 2 * t / length ** 2) / m
    s = np.zeros_like(x)
    chunk = max(1, 2_000_000 // max(1, x.size))
    for a in range(0, n_terms, chunk):
        mm = m[a:a + chunk]
        s += np.sin(np.outer(x, mm) * np.pi / length) @ decay[a:a + chunk]
    return t_boundary + 4.0 * (t_initial - t_boundary) / np.pi * s


def thermal_stress(temperature, bulk_modulus: float, alpha: float, t_reference):
    """Thermal (isotropic) stress -3 K alpha (T - T_ref) [Pa], the paper's sigma^TH.

    The paper's Eq. (Analytical_soln_for_thermal_stress_2D) writes -3K alpha [T - (T0 - T_B)],
    which is not zero in the unperturbed initial state; we use T_ref = T0 (the stress-free
    initial temperature), see docs/paper-deviations.md. ``t_reference``: a scalar or one per point.
    """
    return -3.0 * bulk_modulus * alpha * (np.asarray(temperature, dtype=float) - t_reference)
