"""Pure fitting functions of the ``fit`` stage (numpy only, no I/O, no config).

Least-squares fits are ordinary (unweighted) unless the points come with standard errors
(``polyfit(..., sigma=...)``, the expansion points): the unweighted covariance is the textbook
``s^2 (X^T X)^-1`` with ``s^2 = RSS / (n - p)``; the weighted one is ``(X^T W X)^-1`` times the
Birge factor ``max(1, chi^2 / (n - p))``, so scatter beyond the stated errors widens the result
and errors larger than the scatter are kept (never narrowed). Polynomial coefficients are ordered highest power first
(``a, b, c`` of ``a x^2 + b x + c``), as in the paper's Eqs. 5 and L(T).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


class FitInputError(ValueError):
    """Data that cannot be fitted (too few points, non-finite values, ...)."""


@dataclass
class PolyFit:
    degree: int
    coef: np.ndarray        # (degree+1,) highest power first
    cov: np.ndarray         # (p, p) covariance of coef
    x: np.ndarray           # the points fitted
    y: np.ndarray
    residuals: np.ndarray   # y - model(x)
    sigma: np.ndarray | None = None   # the points' standard errors of a weighted fit (None: unweighted)

    @property
    def chi2_per_dof(self) -> float | None:
        """chi^2 / dof of a weighted fit (None when unweighted or without a degree of freedom)."""
        if self.sigma is None or self.dof <= 0:
            return None
        return float(np.sum((self.residuals / self.sigma) ** 2) / self.dof)

    @property
    def stderr(self) -> np.ndarray:
        return np.sqrt(np.clip(np.diag(self.cov), 0.0, None))

    @property
    def n(self) -> int:
        return int(self.x.size)

    @property
    def dof(self) -> int:
        return self.n - (self.degree + 1)

    @property
    def rms_residual(self) -> float:
        return float(np.sqrt(np.mean(self.residuals ** 2)))

    @property
    def max_abs_residual(self) -> float:
        return float(np.max(np.abs(self.residuals)))

    @property
    def r2(self) -> float:
        ss_tot = float(np.sum((self.y - self.y.mean()) ** 2))
        return float(1.0 - np.sum(self.residuals ** 2) / ss_tot) if ss_tot > 0 else float("nan")

    def __call__(self, x) -> np.ndarray:
        return np.polyval(self.coef, np.asarray(x, dtype=float))

    def summary(self, names: tuple[str, ...]) -> dict:
        return {"coefficients": {k: float(v) for k, v in zip(names, self.coef)},
                "stderr": {k: float(v) for k, v in zip(names, self.stderr)},
                "n_points": self.n, "dof": self.dof, "rms_residual": self.rms_residual,
                "max_abs_residual": self.max_abs_residual, "r2": self.r2}


def polyfit(x, y, degree: int, *, min_points: int | None = None, what: str = "fit",
            sigma=None) -> PolyFit:
    """Least-squares polynomial of ``degree``; needs at least ``degree + 2`` points (one
    degree of freedom left for the standard errors) and ``min_points`` when given. ``sigma``:
    the points' standard errors (weights 1/sigma^2; covariance scaled by the Birge factor
    max(1, chi^2/dof), module docstring)."""
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.shape != y.shape:
        raise FitInputError(f"{what}: x and y have different lengths ({x.size} vs {y.size})")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise FitInputError(f"{what}: data hold non-finite values (NaN or inf)")
    if sigma is not None:
        sigma = np.asarray(sigma, dtype=float).ravel()
        if sigma.shape != y.shape:
            raise FitInputError(f"{what}: {sigma.size} standard errors for {y.size} points")
        if not np.all(np.isfinite(sigma)) or np.any(sigma <= 0):
            raise FitInputError(f"{what}: the points' standard errors must be finite and positive")
    p = degree + 1
    need = max(p + 1, min_points or 0)
    if x.size < need:
        raise FitInputError(f"{what}: too few points for a degree-{degree} fit: {x.size} in the "
                            f"fit window, at least {need} needed")
    if np.unique(x).size < p:
        raise FitInputError(f"{what}: only {np.unique(x).size} distinct x values for a degree-{degree} fit")
    # fit in t = (x - m)/s for conditioning (T^2 at 400 K), then map coefficients and
    # covariance back exactly: the map from t- to x-coefficients is linear (matrix M)
    m = float(x.mean())
    sc = float(np.ptp(x)) or 1.0
    t = (x - m) / sc
    T = np.vander(t, p)
    wgt = np.ones_like(y) if sigma is None else 1.0 / sigma
    q, r = np.linalg.qr(T * wgt[:, None])
    if np.min(np.abs(np.diag(r))) < 1e-12 * np.max(np.abs(np.diag(r))):
        raise FitInputError(f"{what}: the design matrix is rank deficient")
    coef_t = np.linalg.solve(r, q.T @ (y * wgt))
    resid = y - T @ coef_t
    if sigma is None:
        s2 = float(resid @ resid) / (x.size - p)
    else:
        s2 = max(1.0, float(np.sum((resid / sigma) ** 2)) / (x.size - p))
    rinv = np.linalg.inv(r)
    cov_t = s2 * (rinv @ rinv.T)
    shift = np.polynomial.Polynomial([-m / sc, 1.0 / sc])
    M = np.zeros((p, p))
    for j in range(p):
        e = np.zeros(p)
        e[j] = 1.0                                   # highest power first
        poly = np.polynomial.Polynomial(e[::-1])(shift)
        cj = np.zeros(p)
        cj[:poly.coef.size] = poly.coef
        M[:, j] = cj[::-1]
    return PolyFit(degree, M @ coef_t, M @ cov_t @ M.T, x, y, resid, sigma)


def as_quadratic(fit: PolyFit) -> PolyFit:
    """A degree-1 fit b x + c written as a quadratic with a = 0 (coefficients a, b, c and their
    covariance, a's row and column zero), so the quadratic readers (E0 = b, alpha(T), the card's
    a/b/c) take either; ``degree`` still says what was fitted. A quadratic is returned as is."""
    if fit.degree == 2:
        return fit
    if fit.degree != 1:
        raise ValueError(f"as_quadratic: degree {fit.degree}")
    cov = np.zeros((3, 3))
    cov[1:, 1:] = fit.cov
    return PolyFit(1, np.concatenate([[0.0], fit.coef]), cov, fit.x, fit.y, fit.residuals, fit.sigma)


def window_mask(x, lower: float | None = None, upper: float | None = None,
                trim_start: float = 0.0, trim_end: float = 0.0) -> np.ndarray:
    """Points with ``lower <= x <= upper`` (either bound optional), then the first
    ``trim_start`` and last ``trim_end`` fractions of those (in order of x) dropped -- the
    paper's bulk fit "except for the endpoints"."""
    x = np.asarray(x, dtype=float)
    mask = np.isfinite(x)
    if lower is not None:
        mask &= x >= lower
    if upper is not None:
        mask &= x <= upper
    idx = np.flatnonzero(mask)
    idx = idx[np.argsort(x[idx], kind="stable")]
    n = idx.size
    k0 = int(np.floor(trim_start * n + 1e-9))
    k1 = int(np.floor(trim_end * n + 1e-9))
    keep = idx[k0:n - k1] if n - k1 > k0 else idx[:0]
    out = np.zeros(x.shape, dtype=bool)
    out[keep] = True
    return out


def tail_statistics(values, tail_fraction: float) -> tuple[float, float, int]:
    """Mean and standard deviation of the last ``tail_fraction`` of a trace."""
    v = np.asarray(values, dtype=float).ravel()
    v = v[np.isfinite(v)]
    n = max(int(np.ceil(tail_fraction * v.size)), 1) if v.size else 0
    if n < 2:
        raise FitInputError(f"density: {n} sample(s) in the equilibrated tail, at least 2 needed")
    tail = v[-n:]
    return float(tail.mean()), float(tail.std(ddof=1)), n


def seed_spread(fits: list[PolyFit]) -> np.ndarray | None:
    """Sample standard deviation over seeds of each coefficient (None with < 2 seeds)."""
    if len(fits) < 2:
        return None
    return np.std(np.stack([f.coef for f in fits]), axis=0, ddof=1)


def combined_uncertainty(stderr: np.ndarray, spread: np.ndarray | None, n_seeds: int) -> np.ndarray:
    """Uncertainty of a coefficient of the seed-averaged fit: the larger of the fit's own
    standard error and the standard error of the mean over seeds (spread / sqrt(n))."""
    if spread is None:
        return np.asarray(stderr, dtype=float)
    return np.maximum(stderr, spread / np.sqrt(n_seeds))


# ------------------------------------------------------------------ material relations
def tangent_modulus(a: float, b: float, strain) -> np.ndarray:
    """E(eps) = d sigma / d eps = 2 a eps + b of sigma = a eps^2 + b eps + c."""
    return 2.0 * a * np.asarray(strain, dtype=float) + b


def poisson_ratio(E: float, K: float, sE: float = 0.0, sK: float = 0.0) -> tuple[float, float]:
    """nu = (3K - E) / (6K) of isotropic elasticity, with first-order error propagation
    (E and K independent): dnu/dE = -1/(6K), dnu/dK = E/(6K^2)."""
    nu = (3.0 * K - E) / (6.0 * K)
    s = float(np.hypot(sE / (6.0 * K), sK * E / (6.0 * K * K)))
    return float(nu), s


def youngs_from_bulk_and_poisson(K: float, nu: float, sK: float = 0.0, snu: float = 0.0) -> tuple[float, float]:
    """E = 3K (1 - 2 nu) of isotropic elasticity, first-order errors (K, nu independent)."""
    E = 3.0 * K * (1.0 - 2.0 * nu)
    return float(E), float(np.hypot(3.0 * (1.0 - 2.0 * nu) * sK, 6.0 * K * snu))


def isotropic_from_c11_and_bulk(C11: float, K: float, sC: float = 0.0, sK: float = 0.0) -> dict:
    """E, nu and G of an isotropic solid from the uniaxial-strain modulus C11 = K + 4G/3 and K
    (the right reading of the paper's protocol, whose slope is C11): G = 3 (C11 - K)/4,
    E = 9 K G/(3K + G), nu = (3K - 2G)/(2 (3K + G)); errors by first-order propagation
    (numerical derivatives, C11 and K independent)."""
    def f(c, k):
        g = 0.75 * (c - k)
        return np.array([9.0 * k * g / (3.0 * k + g), (3.0 * k - 2.0 * g) / (2.0 * (3.0 * k + g)), g])

    v = f(C11, K)
    hc, hk = 1e-6 * abs(C11) or 1.0, 1e-6 * abs(K) or 1.0
    dc = (f(C11 + hc, K) - f(C11 - hc, K)) / (2 * hc)
    dk = (f(C11, K + hk) - f(C11, K - hk)) / (2 * hk)
    s = np.hypot(dc * sC, dk * sK)
    return {"youngs_modulus": float(v[0]), "youngs_modulus_uncertainty": float(s[0]),
            "poisson_ratio": float(v[1]), "poisson_ratio_uncertainty": float(s[1]),
            "shear_modulus": float(v[2]), "shear_modulus_uncertainty": float(s[2])}


def alpha_secant(coef, T, T0: float) -> np.ndarray:
    """alpha(T) = (L(T) - L(T0)) / (L(T0) (T - T0)) of L(T) = a T^2 + b T + c, i.e. the
    paper's Eq. for alpha-hat; equals (a (T + T0) + b) / L(T0) (finite also at T = T0)."""
    a, b, c = (float(v) for v in coef)
    L0 = a * T0 * T0 + b * T0 + c
    return (a * (np.asarray(T, dtype=float) + T0) + b) / L0


def alpha_secant_uncertainty(coef, cov, T: float, T0: float) -> float:
    """Standard error of alpha_secant at one T from the fit covariance (delta method)."""
    a, b, c = (float(v) for v in coef)
    L0 = a * T0 * T0 + b * T0 + c
    alpha = float(alpha_secant(coef, T, T0))
    grad = np.array([(T + T0) / L0 - alpha * T0 * T0 / L0,
                     1.0 / L0 - alpha * T0 / L0,
                     -alpha / L0])
    return float(np.sqrt(max(grad @ np.asarray(cov) @ grad, 0.0)))


def temperature_for_alpha(coef, alpha: float, T0: float) -> float:
    """The T at which alpha_secant(T) equals ``alpha`` (linear in T): T = (alpha L(T0) - b)/a - T0."""
    a, b, c = (float(v) for v in coef)
    if a == 0.0:
        raise FitInputError("L(T) has no quadratic term: the secant alpha does not depend on T")
    L0 = a * T0 * T0 + b * T0 + c
    return (alpha * L0 - b) / a - T0


@dataclass
class BulkFit:
    """Linear fit of the hydrostatic stress p_r = -pressure against dV/V: p_r = K eps_v + p0."""
    fit: PolyFit
    names: tuple[str, ...] = field(default=("K", "p0"))

    @property
    def K(self) -> float:
        return float(self.fit.coef[0])

    @property
    def p0(self) -> float:
        return float(self.fit.coef[1])


def bulk_fit(volumetric_strain, pressure, *, min_points: int | None = None) -> BulkFit:
    """``pressure`` is LAMMPS's (compression positive); the paper's p_r (Eq. bmod, positive
    slope 3.8 GPa for dilatation) is the hydrostatic stress = -pressure."""
    return BulkFit(polyfit(volumetric_strain, -np.asarray(pressure, dtype=float), 1,
                           min_points=min_points, what="bulk p_r(dV/V) linear fit"))


# ------------------------------------------------------- serially correlated MD series
def block_jackknife(estimate, n_rows: int, n_blocks: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Delete-a-block jackknife of ``estimate(keep)`` (keep: boolean mask over ``n_rows``
    time-ordered rows -> 1-D array of estimates) over ``n_blocks`` contiguous blocks: the full
    estimate and its standard error sqrt((g-1)/g sum (theta_k - mean)^2). Contiguous blocks
    longer than the correlation time keep the serial correlation of MD stress rows, which the
    textbook OLS error ignores (it assumes independent rows)."""
    g = int(n_blocks)
    if g < 2 or n_rows < 2 * g:
        raise FitInputError(f"block jackknife: {n_rows} rows for {g} blocks (at least 2 rows per block)")
    full = np.atleast_1d(np.asarray(estimate(np.ones(n_rows, dtype=bool)), dtype=float))
    edges = np.linspace(0, n_rows, g + 1).round().astype(int)
    thetas = []
    for k in range(g):
        keep = np.ones(n_rows, dtype=bool)
        keep[edges[k]:edges[k + 1]] = False
        thetas.append(np.atleast_1d(np.asarray(estimate(keep), dtype=float)))
    th = np.stack(thetas)
    se = np.sqrt((g - 1) / g * np.sum((th - th.mean(axis=0)) ** 2, axis=0))
    return full, se


def slope_block_jackknife(x, y, degree: int = 1, n_blocks: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Polynomial coefficients of y(x) (highest power first) and their block-jackknife standard
    errors over contiguous blocks of the (time-ordered) rows."""
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    return block_jackknife(lambda k: np.polyfit(x[k], y[k], degree), x.size, n_blocks)


#: the instruments of the isotropic fit lag the stress rows by at least this time [s] (the stress
#: noise is correlated over ~5-10 fs, a barostatted box moves over ~100 fs)
INSTRUMENT_LAG_S = 2.5e-14


def instrument_lag_rows(row_dt_s) -> int:
    """Rows between a stress row and its instruments: INSTRUMENT_LAG_S in rows of ``row_dt_s``
    (at least 1; 10 when the row spacing is unknown)."""
    if not row_dt_s or row_dt_s <= 0:
        return 10
    return max(1, int(np.ceil(INSTRUMENT_LAG_S / row_dt_s - 1e-9)))


def isotropic_elastic_fit(strain, stress, n_blocks: int = 10, lag: int = 0) -> dict:
    """Isotropic Hooke's law fitted to all three normal components of a box-deformation run:
    sigma_ii(t) = lambda tr eps(t) + 2 mu eps_ii(t) + sigma0_i (i = x, y, z; ``strain`` and
    ``stress`` (n, 3) time-ordered rows, SI). In uniaxial-stress tension the barostatted
    lateral box moves by percents and its stress fluctuates by ~0.1 GPa around zero: a fit of
    sigma_xx(eps_xx) alone puts that motion into its noise (sigma_xx = E eps_xx +
    nu (sigma_yy + sigma_zz)), this fit uses it as signal. Returns lambda, mu (the Lame
    constants), K = lambda + 2 mu/3, E = mu (3 lambda + 2 mu)/(lambda + mu),
    nu = lambda / (2 (lambda + mu)), each with a block-jackknife standard error.

    ``lag`` > 0: instrumental variables instead of OLS, the strains ``lag`` rows earlier as the
    instruments (just identified: coef = (Z^T A)^-1 Z^T sigma). A barostat moves the box in
    response to the stress noise, so the current strain is correlated with the current noise
    and OLS is biased; strains from longer ago than the noise's correlation time (a few fs) are
    not, and still follow the current strain (the box moves over ~100 fs)."""
    e = np.asarray(strain, dtype=float)
    s = np.asarray(stress, dtype=float)
    if e.ndim != 2 or e.shape[1] != 3 or e.shape != s.shape:
        raise FitInputError(f"isotropic fit: strain and stress must be (n, 3) arrays, got {e.shape} and {s.shape}")
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(s))):
        raise FitInputError("isotropic fit: data hold non-finite values")
    n = e.shape[0]

    def design(ek):
        m = ek.shape[0]
        tr = ek.sum(axis=1)
        A = np.zeros((3 * m, 5))
        for i in range(3):
            A[i * m:(i + 1) * m, 0] = tr
            A[i * m:(i + 1) * m, 1] = 2.0 * ek[:, i]
            A[i * m:(i + 1) * m, 2 + i] = 1.0
        return A

    lag = int(lag)
    if lag < 0 or lag >= n // 2:
        raise FitInputError(f"isotropic fit: lag {lag} rows for {n} rows")
    e_now, s_now, e_inst = e[lag:], s[lag:], e[:n - lag]

    def estimate(keep):
        ek, sk = e_now[keep], s_now[keep]
        if lag == 0:
            coef = np.linalg.lstsq(design(ek), sk.T.ravel(), rcond=None)[0]
        else:
            Z = design(e_inst[keep])
            coef = np.linalg.solve(Z.T @ design(ek), Z.T @ sk.T.ravel())
        lam, mu = coef[0], coef[1]
        with np.errstate(divide="ignore", invalid="ignore"):
            E = mu * (3 * lam + 2 * mu) / (lam + mu)
            nu = lam / (2 * (lam + mu))
        return np.array([lam, mu, lam + 2 * mu / 3, E, nu])

    A = design(e)
    if np.linalg.matrix_rank(A / np.maximum(np.abs(A).max(axis=0), 1e-300)) < 5:
        raise FitInputError("isotropic fit: the strains do not separate volume and shape changes")
    v, se = block_jackknife(estimate, n - lag, n_blocks)
    names = ("lame_lambda_Pa", "shear_modulus_Pa", "bulk_modulus_Pa", "youngs_modulus_Pa", "poisson_ratio")
    out = {k: float(x) for k, x in zip(names, v)}
    out.update({f"{k}_stderr": float(x) for k, x in zip(names, se)})
    out.update({"n_rows": int(n - lag), "n_blocks": int(n_blocks), "instrument_lag_rows": lag,
                "model": "sigma_ii = lambda tr(eps) + 2 mu eps_ii + sigma0_i over the three components, "
                         + ("OLS" if lag == 0 else f"instrumental variables (the strains {lag} rows earlier)")})
    return out
