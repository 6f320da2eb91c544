"""Analysis functions against answers known in closed form (no LAMMPS)."""
from __future__ import annotations

import numpy as np
import pytest

from mdprops import analysis
from support import ljref


def test_mp_conductivity_recovers_kappa_from_synthetic_profile():
    # Linear profile with |dT/dz| = g on both halves; flux chosen so that kappa = 0.32 W/mK.
    kappa, lz, area, dt = 0.32, 40e-9, 9e-18, 1e-10
    g = 2.5e9
    z = (np.arange(20) + 0.5) / 20 * lz
    T = np.where(z < lz / 2, 250 + g * z, 250 + g * (lz - z))   # cold at z = 0, hot at lz/2
    grad, spread = analysis.mp_gradient(z, T, lz, exclude_bins=1)
    assert grad == pytest.approx(g, rel=1e-12) and spread < 1e-3 * g
    energy = kappa * g * 2 * area * dt     # paper Eq.: Q / (2 A dt) / (dT/dz)
    assert analysis.mp_conductivity(energy, area, dt, grad) == pytest.approx(kappa, rel=1e-12)
    # the factor 2 matters: a single-path formula would give twice the value
    assert analysis.mp_conductivity(energy, area / 2, dt, grad) == pytest.approx(2 * kappa)


def test_tail_stats_and_dedupe():
    v = np.r_[np.zeros(80), np.ones(20) * 5.0]
    m, s, n = analysis.tail_stats(v, 0.2)
    assert (m, s, n) == (5.0, 0.0, 20)
    step, val = analysis.dedupe_steps(np.array([0, 10, 20, 20, 30]), np.array([1, 2, 3, 4, 5]))
    assert step.tolist() == [0, 10, 20, 30] and val.tolist() == [1, 2, 4, 5]


def test_average_curves_mean_and_std():
    x = np.linspace(0, 0.05, 11)
    g, m, s = analysis.average_curves([x, x], [2 * x, 4 * x])
    assert np.allclose(g, x) and np.allclose(m, 3 * x) and np.allclose(s, np.sqrt(2) * x)


def test_force_evaluation_lengths_lag_one_step():
    L0, rdt = 10.0, 1e-4
    n = np.arange(0, 50, 10)
    L = L0 * (1 + rdt * n)
    eff = analysis.force_evaluation_lengths(L, rdt)
    assert eff[0] == L0 and np.allclose(eff[1:], L0 * (1 + rdt * (n[1:] - 1)))


def test_bulk_modulus_and_secant_expansion():
    ev = np.linspace(0, 0.025, 26)
    assert analysis.bulk_modulus_from_pressure(ev, 1e5 - 3.8e9 * ev) == pytest.approx(3.8e9)
    # paper fit L(T) = 5.491e-6 T^2 + 2.5e-3 T + 131.8 (A), Eq. (alpha) with T0 = 300 K, T = 400 K:
    # (L(400) - L(300)) / (L(300) 100) = 0.63435 / 133.04419 / 100 = 4.7680e-5 /K
    T = np.array([300.0, 400.0])
    L = 5.491e-6 * T ** 2 + 2.5e-3 * T + 131.8
    assert analysis.secant_expansion(T, L, 300.0)[1] == pytest.approx(4.7680e-5, rel=1e-4)


def test_lattice_sums_reproduce_published_fcc_constants():
    # Full-range LJ fcc (Lennard-Jones & Ingham lattice sums; Kittel): r0 = 1.09017 sigma,
    # U = 2 (A12/r0^12 - A6/r0^6) = -8.6102 eps, B0 = 75 eps/sigma^3. A 12 sigma cutoff misses
    # ~0.06% of the energy (r^-6 tail) -> tolerances 0.1% (a, U) and 0.5% (B0, rounded to 75).
    a = ljref.equilibrium_lattice_constant(12.0)
    assert a / np.sqrt(2) == pytest.approx(ljref.FCC_R0, rel=1e-3)
    u_pub = 2 * (ljref.FCC_A12 / ljref.FCC_R0 ** 12 - ljref.FCC_A6 / ljref.FCC_R0 ** 6)
    assert u_pub == pytest.approx(-8.6102, abs=1e-3)
    assert ljref.lattice_energy(np.sqrt(2) * ljref.FCC_R0, 12.0) == pytest.approx(u_pub, rel=1e-3)
    assert ljref.lattice_bulk_modulus(a, 12.0) == pytest.approx(ljref.FCC_B0, rel=5e-3)


def test_second_virial_matches_tabulated_value():
    # B2*/b0 at T* = 2 for the full LJ potential: -0.6276 (b0 = 2 pi sigma^3 / 3; standard tables)
    assert ljref.second_virial(2.0, 30.0) / (2 * np.pi / 3) == pytest.approx(-0.6276, abs=3e-3)


def test_thermo_of_an_interrupted_run_is_kept(tmp_path):
    """lammps.formats.LogFile drops a run without 'Loop time' (killed); a resumed segment still
    needs those rows, so engine.read_thermo adds them."""
    from mdprops.engine import read_thermo

    log = tmp_path / "log.lammps"
    log.write_text("LAMMPS\n   Step Temp Density\n 0 300 1.0\n 10 301 1.1\n"
                   "Loop time of 1.0 on 1 procs for 10 steps with 5 atoms\n"
                   "   Step Temp Density\n 10 301 1.1\n 20 302 1.2\n 30 30")
    th = read_thermo(log)
    assert th["Step"].tolist() == [0, 10, 10, 20]
    assert th["Density"].tolist() == [1.0, 1.1, 1.1, 1.2]


def test_block_trend_flags_a_transient_and_passes_a_steady_series():
    """A Muller-Plathe kappa that is still falling (exponential approach, as the profile builds
    up) is flagged; noise around a constant is not (seeded: 2 standard errors is a ~5% test,
    so the seed is fixed and the slope is checked against its own error)."""
    rng = np.random.default_rng(3)
    t = np.arange(1, 7) * 0.25e-12
    transient = 0.3 + 0.6 * np.exp(-t / 1e-12) + rng.normal(0, 0.01, t.size)
    tr = analysis.block_trend(transient, t)
    assert tr["significant"] and tr["slope_per_s"] < 0 and tr["drift"] < -0.2
    steady = 0.3 + rng.normal(0, 0.01, t.size)
    st = analysis.block_trend(steady, t)
    assert not st["significant"] and abs(st["drift"]) < 0.05
    assert analysis.block_trend([0.3, 0.31], t[:2])["significant"] is None   # too few blocks


def test_statistical_inefficiency_of_correlated_series():
    """AR(1) series x_t = phi x_(t-1) + e_t have g = (1 + phi)/(1 - phi) exactly and a standard
    error of the mean sqrt(var(x) g / n). Over 400 replicas of 4000 samples: the mean g within
    10 % of the exact one (Sokal's window truncates a few % of the tail), the mean stated
    error within 10 % of the exact error, and the replicas' own scatter of the mean within 15 %
    of it (400 replicas know a standard deviation to 3.5 %)."""
    from scipy.signal import lfilter

    rng = np.random.default_rng(3)
    n, reps = 4000, 400
    for phi in (0.0, 0.8, 0.95):
        g_exact = (1 + phi) / (1 - phi)
        se_exact = np.sqrt(g_exact / (1 - phi ** 2) / n)
        gs, ses, means = [], [], []
        for _ in range(reps):
            e = rng.normal(size=n)
            x = lfilter([1.0], [1.0, -phi], e, zi=[phi * rng.normal() / np.sqrt(1 - phi ** 2)])[0]
            m, se, g, k = analysis.mean_with_error(x)
            assert k == n
            gs.append(g), ses.append(se), means.append(m)
        assert np.mean(gs) == pytest.approx(g_exact, rel=0.1)
        assert np.mean(ses) == pytest.approx(se_exact, rel=0.1)
        assert np.std(means) == pytest.approx(se_exact, rel=0.15)
    assert analysis.statistical_inefficiency(np.ones(10)) == 1.0
    assert analysis.statistical_inefficiency([1.0, 2.0]) == 1.0
