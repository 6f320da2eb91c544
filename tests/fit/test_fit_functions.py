"""The pure fitting functions (mdprops.fit.fitting) and the paper's own numbers."""
import numpy as np
import pytest

from fit_helpers import ols_cov
from mdprops.fit import fitting as F
from mdprops.fit.config import PAPER_ALPHA_TEMPERATURE

PAPER_L = (5.4910e-6, 2.5e-3, 131.8)      # Angstrom, K


def test_polyfit_matches_numpy_and_reports_calibrated_errors():
    """Over 400 seeded replicas the reported 2-sigma intervals must cover the truth ~95 %
    (binomial sd of the coverage 1.1 %: bounds 0.91..0.99 are > 3.5 sd wide)."""
    rng = np.random.default_rng(11)
    x = np.linspace(0, 0.05, 60)
    true = np.array([-66.7e9, 6.39e9, -0.0128e9])
    sigma = 5e6
    hits = np.zeros(3)
    n = 400
    for _ in range(n):
        y = np.polyval(true, x) + rng.normal(0, sigma, x.size)
        f = F.polyfit(x, y, 2)
        hits += np.abs(f.coef - true) <= 2 * f.stderr
    np.testing.assert_allclose(f.coef, np.polyfit(x, y, 2), rtol=1e-9)
    c_np = np.polyfit(x, y, 2, cov=True)[1]
    np.testing.assert_allclose(f.cov, c_np, rtol=1e-6)
    assert np.all((hits / n > 0.91) & (hits / n < 0.99)), hits / n
    # stderr close to the analytic sigma (X^T X)^-1 with the true sigma (dof 57: +-30 %)
    assert np.all(np.abs(f.stderr / np.sqrt(np.diag(ols_cov(x, 2, sigma))) - 1) < 0.3)


def test_polyfit_refuses_too_few_points_and_nan():
    with pytest.raises(F.FitInputError, match="too few points"):
        F.polyfit([0, 1, 2], [0, 1, 4], 2)
    with pytest.raises(F.FitInputError, match="too few points"):
        F.polyfit(np.arange(5), np.arange(5.0), 2, min_points=6)
    with pytest.raises(F.FitInputError, match="non-finite"):
        F.polyfit(np.arange(6), [0, 1, np.nan, 3, 4, 5], 1)


def test_window_mask_bounds_and_trim():
    x = np.linspace(0, 1, 21)
    m = F.window_mask(x, 0.1, 0.9)
    assert x[m].min() == pytest.approx(0.1) and x[m].max() == pytest.approx(0.9) and m.sum() == 17
    m = F.window_mask(x, trim_start=0.1, trim_end=0.2)            # 21 -> drop 2 and 4
    assert m.sum() == 15 and not m[:2].any() and not m[-4:].any()
    m = F.window_mask(x[::-1], trim_start=0.1)                  # order of x, not of storage
    assert not m[-2:].any()


def test_paper_alpha_temperature():
    """The T (T0 = 300 K) at which the paper's L(T) gives its tabulated 4.723e-5 /K."""
    T_star = F.temperature_for_alpha(PAPER_L, 4.723e-5, 300.0)
    assert F.alpha_secant(PAPER_L, T_star, 300.0) == pytest.approx(4.723e-5, rel=1e-12)
    assert abs(T_star - PAPER_ALPHA_TEMPERATURE) < 0.5           # the documented default
    a = float(F.alpha_secant(PAPER_L, PAPER_ALPHA_TEMPERATURE, 300.0))
    assert abs(a / 4.723e-5 - 1) < 1e-3
    # the secant alpha is the definition of the paper's Eq.: check against the raw formula
    L = lambda T: np.polyval(PAPER_L, T)
    T = 350.0
    assert F.alpha_secant(PAPER_L, T, 300.0) == pytest.approx((L(T) - L(300)) / (L(300) * (T - 300)), rel=1e-12)


def test_alpha_uncertainty_matches_monte_carlo():
    rng = np.random.default_rng(5)
    T = np.arange(310.0, 401.0, 10.0)
    true = np.array(PAPER_L) * 1e-10
    sigma = 2e-13
    cov = ols_cov(T, 2, sigma)
    se = F.alpha_secant_uncertainty(true, cov, 389.0, 300.0)
    draws = [float(F.alpha_secant(np.polyfit(T, np.polyval(true, T) + rng.normal(0, sigma, T.size), 2), 389.0, 300.0))
             for _ in range(2000)]
    # sd of a sample sd from 2000 draws: 1.6 %; delta method exact here to first order
    assert np.std(draws) == pytest.approx(se, rel=0.08)


def test_poisson_ratio_from_the_paper_table():
    nu, s = F.poisson_ratio(6.39e9, 3.8e9)
    assert nu == pytest.approx(0.21974, abs=1e-5)        # the paper's Table says 0.218
    assert abs(nu - 0.218) / 0.218 < 0.01
    assert s == 0.0


def test_bulk_fit_sign_convention():
    """LAMMPS pressure (compression positive) -> p_r = -pressure has the positive slope K."""
    ev = np.linspace(0, 0.025, 30)
    pressure = -(3.8e9 * ev - 0.0107e9)
    b = F.bulk_fit(ev, pressure)
    assert b.K == pytest.approx(3.8e9) and b.p0 == pytest.approx(-0.0107e9)


def test_tangent_modulus():
    np.testing.assert_allclose(F.tangent_modulus(-66.7e9, 6.39e9, [0.0, 0.01]), [6.39e9, 6.39e9 - 1.334e9])


# ----------------------------------------------- serially correlated rows (MD stress series)
def _ar1(rng, n, rho, sigma, shape=()):
    """AR(1) noise with stationary std sigma and lag-1 correlation rho (MD stress rows)."""
    out = np.zeros((n,) + shape)
    out[0] = sigma * rng.standard_normal(shape)
    for k in range(1, n):
        out[k] = rho * out[k - 1] + sigma * np.sqrt(1 - rho * rho) * rng.standard_normal(shape)
    return out


def test_block_jackknife_slope_error_matches_the_scatter_of_correlated_series():
    """Over 300 realisations of a ramp with AR(1) noise (lag-1 correlation 0.8: the stress rows of
    a thermo output every few fs), the block-jackknife standard error of the slope agrees with the
    actual scatter of the fitted slopes within 25 % (300 realisations: the scatter itself is known to
    ~4 %; the jackknife over 10 blocks is biased low by a few %), while the OLS error, which assumes
    independent rows, is too small by about sqrt((1 + rho)/(1 - rho)) = 3."""
    from mdprops.fit.fitting import polyfit, slope_block_jackknife
    rng = np.random.default_rng(7)
    x = np.linspace(0.0, 0.05, 1000)
    slopes, jk, ols = [], [], []
    for _ in range(300):
        y = 5e9 * x + _ar1(rng, x.size, 0.8, 0.4e9)
        coef, se = slope_block_jackknife(x, y, 1, 10)
        slopes.append(coef[0]); jk.append(se[0]); ols.append(polyfit(x, y, 1).stderr[0])
    actual = np.std(slopes, ddof=1)
    assert np.mean(slopes) == pytest.approx(5e9, abs=3 * actual / np.sqrt(300))
    assert 0.75 < np.mean(jk) / actual < 1.25
    assert np.mean(ols) / actual < 0.5


def test_isotropic_elastic_fit_recovers_lame_constants():
    """Noise-free isotropic Hooke data give lambda, mu (and K, E, nu from them) to round-off;
    with correlated noise the estimates lie within 3 jackknife standard errors of the truth."""
    from mdprops.fit.fitting import isotropic_elastic_fit
    lam, mu = 4.0e9, 1.5e9
    n = 3000
    t = np.linspace(0.0, 1.0, n)
    eps = np.column_stack([0.05 * t, -0.015 * t + 0.01 * np.sin(40 * t), -0.012 * t + 0.008 * np.cos(31 * t)])
    sig = lam * eps.sum(axis=1)[:, None] + 2 * mu * eps + np.array([1e8, -2e7, 3e7])
    r = isotropic_elastic_fit(eps, sig)
    K, E, nu = lam + 2 * mu / 3, mu * (3 * lam + 2 * mu) / (lam + mu), lam / (2 * (lam + mu))
    for key, want in (("lame_lambda_Pa", lam), ("shear_modulus_Pa", mu), ("bulk_modulus_Pa", K),
                      ("youngs_modulus_Pa", E), ("poisson_ratio", nu)):
        assert r[key] == pytest.approx(want, rel=1e-9), key
    rng = np.random.default_rng(3)
    r = isotropic_elastic_fit(eps, sig + _ar1(rng, n, 0.7, 0.3e9, (3,)))
    for key, want in (("lame_lambda_Pa", lam), ("shear_modulus_Pa", mu), ("youngs_modulus_Pa", E),
                      ("poisson_ratio", nu)):
        assert abs(r[key] - want) < 3 * r[f"{key}_stderr"], (key, r[key], r[f"{key}_stderr"])
        assert r[f"{key}_stderr"] < 0.5 * abs(want), key          # the test can tell a wrong answer


def test_isotropic_elastic_fit_refuses_a_box_that_only_changes_volume():
    from mdprops.fit.fitting import FitInputError, isotropic_elastic_fit
    e = np.repeat(np.linspace(0, 0.02, 100)[:, None], 3, axis=1)      # hydrostatic only: mu not separable
    with pytest.raises(FitInputError, match="volume and shape"):
        isotropic_elastic_fit(e, 3e9 * e)


def test_instrumental_isotropic_fit_removes_the_barostat_feedback_bias():
    """A lateral box that moves in response to its stress (a first-order barostat, d eps/dt =
    -g sigma, relaxing over ~30 rows; lateral strain std 1.6 %, as the 3,168-atom box wanders)
    makes the current strain correlated with the current noise: OLS is then biased (measured:
    mu 0.70 instead of 1.5 GPa, 8 errors off), the strains 20 rows earlier as instruments are not
    (noise correlated over ~3 rows; measured 1.54 +- 0.07 GPa). IV within 3 jackknife errors of the
    truth, OLS more than 3 away: the test tells the two apart."""
    from mdprops.fit.fitting import isotropic_elastic_fit
    rng = np.random.default_rng(5)
    lam, mu, n = 4.0e9, 1.5e9, 20000
    noise = _ar1(rng, n, 0.5, 0.4e9, (3,))
    eps = np.zeros((n, 3))
    sig = np.zeros((n, 3))
    ramp = np.linspace(0.0, 0.05, n)
    lat = np.zeros(2)
    for k in range(n):
        e = np.array([ramp[k], lat[0], lat[1]])
        s = lam * e.sum() + 2 * mu * e + noise[k]
        eps[k], sig[k] = e, s
        lat -= 5e-12 * s[1:]            # the lateral box follows its stress (first-order barostat)
    ols = isotropic_elastic_fit(eps, sig)
    iv = isotropic_elastic_fit(eps, sig, lag=20)
    assert abs(iv["shear_modulus_Pa"] - mu) < 3 * iv["shear_modulus_Pa_stderr"], iv
    assert abs(ols["shear_modulus_Pa"] - mu) > 3 * ols["shear_modulus_Pa_stderr"], ols
    assert iv["instrument_lag_rows"] == 20 and "instrumental" in iv["model"]


def test_weighted_polyfit_coverage_and_birge_factor():
    """Weighted fit of five heteroscedastic points (the expansion stage's L(T)): over 400 seeded
    replicas with the true errors the 2-sigma intervals of the slope cover ~95 % (bounds as
    above; with only 3 dof the Birge factor max(1, chi^2/dof) makes them a little wider, so
    the upper bound is 0.995). With errors understated 10x the factor restores intervals of
    the right width; with errors overstated 10x it leaves them wide (never narrows)."""
    rng = np.random.default_rng(5)
    x = np.array([300.0, 350.0, 400.0, 450.0, 500.0])
    true = np.array([3.4e-9 * 4.7e-5, 3.36e-9])
    sig = np.array([1.0, 2.0, 1.0, 3.0, 1.5]) * 1.5e-12
    hits, slopes, se_true, se_small, se_big = 0, [], [], [], []
    n = 400
    for _ in range(n):
        y = np.polyval(true, x) + rng.normal(0, 1, x.size) * sig
        f = F.polyfit(x, y, 1, sigma=sig)
        hits += abs(f.coef[0] - true[0]) <= 2 * f.stderr[0]
        slopes.append(f.coef[0])
        se_true.append(f.stderr[0])
        se_small.append(F.polyfit(x, y, 1, sigma=sig / 10).stderr[0])
        se_big.append(F.polyfit(x, y, 1, sigma=sig * 10).stderr[0])
    c_np, cov_np = np.polyfit(x, y, 1, w=1 / sig, cov="unscaled")
    np.testing.assert_allclose(f.coef, c_np, rtol=1e-9)
    np.testing.assert_allclose(f.cov, cov_np * max(1.0, f.chi2_per_dof), rtol=1e-6)
    assert 0.91 < hits / n < 0.995, hits / n
    spread = float(np.std(slopes))
    analytic = float(np.sqrt(cov_np[0, 0]))
    assert spread == pytest.approx(analytic, rel=0.1)                 # the weighted fit's own scatter
    assert np.median(se_small) == pytest.approx(spread, rel=0.3)       # understated errors: restored
    assert np.median(se_big) == pytest.approx(10 * analytic, rel=1e-6)  # overstated: kept, not narrowed
    with pytest.raises(F.FitInputError, match="standard errors"):
        F.polyfit(x, y, 1, sigma=np.zeros(5))
