"""MD analysis as plain typed functions (SI in, SI out). No LAMMPS, no I/O."""
from __future__ import annotations

from typing import Sequence

import numpy as np


def tail_stats(values: np.ndarray, fraction: float) -> tuple[float, float, int]:
    """Mean and standard deviation of the last ``fraction`` of a series (and how many samples)."""
    v = np.asarray(values, float)
    n = max(1, int(round(len(v) * fraction)))
    tail = v[-n:]
    return float(tail.mean()), float(tail.std(ddof=1) if n > 1 else 0.0), n


def dedupe_steps(step: np.ndarray, *columns: np.ndarray) -> tuple[np.ndarray, ...]:
    """Keep the last row of every step (resumed runs repeat the restart step)."""
    step = np.asarray(step)
    _, idx = np.unique(step[::-1], return_index=True)
    keep = np.sort(len(step) - 1 - idx)
    return (step[keep],) + tuple(np.asarray(c)[keep] for c in columns)


def engineering_strain(length: np.ndarray) -> np.ndarray:
    """(L - L0)/L0 with L0 the first sample."""
    length = np.asarray(length, float)
    return length / length[0] - 1.0


def force_evaluation_lengths(length: np.ndarray, rate_times_dt: float) -> np.ndarray:
    """Box length at which the stress of each thermo row was evaluated under ``fix deform``.

    LAMMPS deforms the box at the end of a step, after the forces (and the virial) of that step
    were computed, so the stress printed at step n belongs to the box of step n-1:
    L(n-1) = L(n) - L0 * erate * dt (erate style). Row 0 (setup) is unshifted."""
    length = np.asarray(length, float).copy()
    length[1:] -= length[0] * rate_times_dt
    return length


def volumetric_strain(volume: np.ndarray) -> np.ndarray:
    volume = np.asarray(volume, float)
    return volume / volume[0] - 1.0


def average_curves(xs: Sequence[np.ndarray], ys: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Average of curves y_k(x_k) on the common x range, interpolated onto the first curve's grid."""
    x_ref = np.asarray(xs[0], float)
    lo = max(float(np.min(x)) for x in xs)
    hi = min(float(np.max(x)) for x in xs)
    grid = x_ref[(x_ref >= lo - 1e-15) & (x_ref <= hi + 1e-15)]
    stack = np.array([np.interp(grid, np.asarray(x, float), np.asarray(y, float)) for x, y in zip(xs, ys)])
    std = stack.std(axis=0, ddof=1) if len(stack) > 1 else np.zeros_like(grid)
    return grid, stack.mean(axis=0), std


def linear_slope(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Least-squares slope and intercept."""
    a, b = np.polyfit(np.asarray(x, float), np.asarray(y, float), 1)
    return float(a), float(b)


def bulk_modulus_from_pressure(volumetric: np.ndarray, pressure: np.ndarray) -> float:
    """K = -dP/d(dV/V) (LAMMPS sign: compression positive)."""
    return -linear_slope(volumetric, pressure)[0]


# ------------------------------------------------------------------ Muller-Plathe
def mp_fit_bins(n: int, exclude_bins: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Bin indices of the two gradient fits of a Muller-Plathe profile of ``n`` bins (cold slab
    bin 0, hot slab bin n/2): each half without the slabs and ``exclude_bins`` neighbours on
    each side (all bins between the slabs when that leaves fewer than 2)."""
    half = n // 2
    idx = np.arange(n)
    first = idx[(idx > exclude_bins) & (idx < half - exclude_bins)]
    second = idx[(idx > half + exclude_bins) & (idx < n - exclude_bins)]
    if len(first) < 2 or len(second) < 2:
        first = idx[(idx > 0) & (idx < half)]
        second = idx[(idx > half) & (idx < n)]
    return first, second


def block_mean_error(values) -> tuple[float, float, float, int]:
    """(mean, std (ddof 1), standard error std/sqrt(n), n) of block estimates; std and error are
    0 for a single block. The blocks must be longer than the correlation time for the error to
    be that of the mean."""
    v = np.asarray(values, float)
    n = int(v.size)
    if n == 0:
        return float("nan"), float("nan"), float("nan"), 0
    sd = float(v.std(ddof=1)) if n > 1 else 0.0
    return float(v.mean()), sd, sd / np.sqrt(n), n


def block_trend(values, times) -> dict:
    """Least-squares trend of block estimates ``values`` against their times [s]: the slope
    [unit/s], its standard error, the drift it implies across the blocks (slope x time span) and
    whether that drift is significant (|slope| > 2 standard errors). A significant trend means
    the blocks are not yet samples of one steady state (e.g. a Muller-Plathe profile still
    building up), so their mean and standard error describe a transient. Needs 3 blocks."""
    v, t = np.asarray(values, float), np.asarray(times, float)
    if v.size < 3:
        return {"slope_per_s": None, "slope_se_per_s": None, "drift": None, "significant": None,
                "blocks": int(v.size)}
    coef, cov = np.polyfit(t - t.mean(), v, 1, cov=True)    # cov scaled by RSS / (n - 2)
    slope, se = float(coef[0]), float(np.sqrt(cov[0, 0]))
    return {"slope_per_s": slope, "slope_se_per_s": se, "drift": slope * float(t.max() - t.min()),
            "significant": bool(abs(slope) > 2.0 * se), "blocks": int(v.size)}


def linear_r2(x, y) -> float:
    """Coefficient of determination of the least-squares line through (x, y)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    a, b = np.polyfit(x, y, 1)
    ss = float(np.sum((y - y.mean()) ** 2))
    return float(1.0 - np.sum((y - (a * x + b)) ** 2) / ss) if ss > 0 else float("nan")


def mp_gradient(z: np.ndarray, temperature: np.ndarray, lz: float, exclude_bins: int = 1) -> tuple[float, float]:
    """|dT/dz| from a Muller-Plathe profile (exchange slabs at bin 0 and bin n/2).

    Fits a line to each half (slab bins and ``exclude_bins`` neighbours excluded) and returns the
    mean of the two |slopes| and half their difference (a spread estimate)."""
    first, second = mp_fit_bins(len(z), exclude_bins)
    s1 = linear_slope(z[first], temperature[first])[0] if len(first) >= 2 else np.nan
    s2 = linear_slope(z[second], temperature[second])[0] if len(second) >= 2 else np.nan
    return float(np.nanmean([abs(s1), abs(s2)])), float(abs(abs(s1) - abs(s2)) / 2)


def mp_conductivity(energy_J: float, area_m2: float, duration_s: float, gradient_K_per_m: float) -> float:
    """Paper Eq. (TC): kappa = [Q / (2 A dt)] / |dT/dz|; the 2 accounts for the two directions the
    heat flows from the hot slab in a periodic box."""
    return float(abs(energy_J) / (2.0 * area_m2 * duration_s) / gradient_K_per_m)


def slab_delta_t(temperature: np.ndarray) -> float:
    """Hot (bin n/2) minus cold (bin 0) slab temperature."""
    n = len(temperature)
    return float(temperature[n // 2] - temperature[0])


# ------------------------------------------------------------------ expansion
def secant_expansion(t: np.ndarray, length: np.ndarray, t0: float) -> np.ndarray:
    """Paper Eq. (alpha): alpha(T) = (L(T) - L(T0)) / (L(T0) (T - T0)), L(T0) interpolated."""
    t = np.asarray(t, float)
    length = np.asarray(length, float)
    order = np.argsort(t)
    l0 = float(np.interp(t0, t[order], length[order]))
    with np.errstate(divide="ignore", invalid="ignore"):
        return (length - l0) / (l0 * (t - t0))


def statistical_inefficiency(values, window_c: float = 5.0) -> float:
    """g = 1 + 2 sum_{t>=1} rho(t) of a stationary series (in samples), with Sokal's automatic
    window: the sum stops at the first lag M >= window_c * tau(M), tau(M) = (1 + 2 sum_{t<=M}
    rho(t)) / 2. var(mean) = g var(x) / n. Returns 1 for uncorrelated or too-short series
    (g is at least 1: an anticorrelated series is not credited with a smaller error)."""
    x = np.asarray(values, float).ravel()
    n = x.size
    if n < 4:
        return 1.0
    d = x - x.mean()
    var = float(d @ d) / n
    if var <= 0.0:
        return 1.0
    f = np.fft.rfft(d, 2 * n)                     # zero-padded: the linear, not circular, autocovariance
    acov = np.fft.irfft(f * np.conj(f))[:n] / np.arange(n, 0, -1)
    rho = acov / var
    tau = 0.5
    for m in range(1, n // 2):
        tau += rho[m]
        if m >= window_c * tau:
            break
    return float(max(1.0, 2.0 * tau))


def mean_with_error(values, window_c: float = 5.0) -> tuple[float, float, float, int]:
    """(mean, standard error of the mean from the statistical inefficiency g, g, n) of a
    correlated series: sem = std sqrt(g / n). n_eff = n / g independent samples."""
    x = np.asarray(values, float).ravel()
    n = int(x.size)
    if n == 0:
        return float("nan"), float("nan"), float("nan"), 0
    g = statistical_inefficiency(x, window_c)
    sd = float(x.std(ddof=1)) if n > 1 else 0.0
    return float(x.mean()), sd * float(np.sqrt(g / n)), g, n
