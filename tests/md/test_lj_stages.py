"""The stage drivers are force-field agnostic: run them on Lennard-Jones argon (units real) where
the answer is known, and compare. Reduced units: eps = 1.654e-21 J, sigma = 3.405 A, m = 39.948 u."""
from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from support import ljref

from .conftest import CONFIGS, mdsph, run_stage

EPS, SIG, KB = 1.654e-21, 3.405e-10, 1.380649e-23
MASS = 39.948e-3 / 6.02214076e23
P_UNIT = EPS / SIG ** 3                              # Pa per eps/sigma^3
KAPPA_UNIT = KB / SIG ** 2 * np.sqrt(EPS / MASS)     # W/mK per reduced conductivity
LJ = CONFIGS / "lj"


@pytest.fixture(scope="module")
def fcc(tmp_path_factory):
    root = tmp_path_factory.mktemp("lj_fcc")
    eq = run_stage("equilibrate", LJ / "fcc_equilibrate.yaml", root / "eq")
    return root, eq


def test_fcc_minimised_lattice_constant_matches_lattice_sum(fcc):
    root, eq = fcc
    a = eq["results"]["final_box_m"][0] / 4 / SIG
    # CG + box/relax to 0 Pa must find the static equilibrium of the rc = 2.5 sigma truncation
    assert a == pytest.approx(ljref.equilibrium_lattice_constant(2.5), rel=2e-4)


def test_equilibrate_writes_an_h5md_trajectory_mdanalysis_reads(fcc):
    """trajectory.h5md: every dumped step once (0, 10, 20 for the 20-step segment with frames
    on the 10-step thermo grid), time from the segment's 10 fs step, H5MD-conformant, and the
    last frame is the structure the stage wrote as final.data."""
    import MDAnalysis as mda

    from mdsph.h5md import check_h5md

    root, eq = fcc
    path = root / "eq" / "trajectory.h5md"
    assert check_h5md(path) == []
    u = mda.Universe(str(root / "eq" / "final.data"), str(path), topology_format="DATA",
                     atom_style="id type charge x y z")
    steps = [int(ts.data["step"]) for ts in u.trajectory]
    times = [float(ts.time) for ts in u.trajectory]
    assert steps == [0, 10, 20] and eq["results"]["trajectory_frames"] == 3
    np.testing.assert_allclose(times, [0.0, 0.1, 0.2], rtol=1e-6)         # ps
    final = mda.Universe(str(root / "eq" / "final.data"), atom_style="id type charge x y z")
    u.trajectory[-1]
    # same configuration up to the box origin (MDAnalysis puts a dump's box at 0) and images
    box = final.dimensions[:3]
    d = u.atoms.positions - final.atoms.positions
    d -= box * np.round(d / box)
    d -= d[0]
    d -= box * np.round(d / box)
    assert np.abs(d).max() < 1e-3
    assert u.atoms.n_atoms == eq["results"]["n_atoms"] == 256


def test_fcc_tensile_stress_matches_lattice_sum(fcc):
    """At T = 0.01 K the crystal deforms affinely (remap x, no forces by symmetry), so the virial
    sigma_xx(eps) must equal the static lattice sum along the uniaxial-strain path. Tolerance 1%
    of the peak stress: the residual pressure left by the box relaxation is ~3e4 Pa (0.03%) and
    the lattice constant is read back from an 8-digit data file."""
    root, eq = fcc
    s = run_stage("tensile", LJ / "fcc_tensile.yaml", root / "tensile", f"input={root / 'eq'}")
    a = eq["results"]["final_box_m"][0] / 4 / SIG
    with h5py.File(root / "tensile" / "data.h5") as h5:
        e, sig = h5["/average/strain"][:], h5["/average/stress_xx"][:]
    ref = -np.array([ljref.lattice_pressure_tensor(a, (x, 0, 0), 2.5)[0, 0] for x in e]) * P_UNIT
    assert e.max() > 0.035
    assert np.max(np.abs(sig - ref)) < 0.01 * np.max(np.abs(ref))
    # small-strain slope = C11 of the static lattice (uniaxial strain, lateral box fixed)
    h = 1e-4
    c11 = -(ljref.lattice_pressure_tensor(a, (h, 0, 0), 2.5)[0, 0] - ljref.lattice_pressure_tensor(a, (-h, 0, 0), 2.5)[0, 0]) / (2 * h) * P_UNIT
    lim = e <= 0.005
    slope = np.polyfit(e[lim], sig[lim], 1)[0]
    assert slope == pytest.approx(c11, rel=0.02)


def test_fcc_bulk_pressure_matches_lattice_sum(fcc):
    """P(dV/V) of the triaxially expanded crystal vs the static lattice sum (same argument as
    above); the tangent bulk modulus at dV/V -> 0 vs the lattice-sum K (2%: a 3-point slope)."""
    root, eq = fcc
    s = run_stage("bulk", LJ / "fcc_bulk.yaml", root / "bulk", f"input={root / 'eq'}")
    a = eq["results"]["final_box_m"][0] / 4 / SIG
    with h5py.File(root / "bulk" / "data.h5") as h5:
        ev, p = h5["/average/volumetric_strain"][:], h5["/average/pressure"][:]
    ref = np.array([np.trace(ljref.lattice_pressure_tensor(a, ((1 + x) ** (1 / 3) - 1,) * 3, 2.5)) / 3 for x in ev]) * P_UNIT
    assert s["results"]["max_volumetric_strain"] >= 0.025
    assert np.max(np.abs(p - ref)) < 0.01 * np.max(np.abs(ref))
    k0 = -np.polyfit(ev[:4], p[:4], 1)[0]
    assert k0 == pytest.approx(ljref.lattice_bulk_modulus(a, 2.5) * P_UNIT, rel=0.02)


def test_dilute_gas_expansion_follows_equation_of_state(tmp_path):
    """NPT box length of a dilute LJ gas at T = 2, 2.5, 3 eps/kB and P = 0.02 eps/sigma^3 vs
    L^3 = (N + 1) kB T / P (1 + B2 rho) (isothermal-isobaric ideal gas + second virial term).
    Tolerance 0.6% in L: instantaneous L fluctuates by 1/(3 sqrt N) = 1.05%; the run averages
    ~50 barostat periods per point (expected error ~0.15-0.3%)."""
    run_stage("equilibrate", LJ / "gas_equilibrate.yaml", tmp_path / "eq")
    s = run_stage("expansion", LJ / "gas_expansion.yaml", tmp_path / "x", f"input={tmp_path / 'eq'}")
    P, N = 8.3894e5, 1000
    with h5py.File(tmp_path / "x" / "data.h5") as h5:
        T, L = h5["/series/temperature"][:], h5["/series/length"][:]
        target = h5["/series/target_temperature"][:]
        L_err = h5["/series/length_error"][:]
        g = h5["/series/volume_statistical_inefficiency"][:]
    assert target.tolist() == [239.6, 299.5, 359.4]
    assert np.allclose(T, target, rtol=0.02)
    z = []
    for t, l, e in zip(T, L, L_err):
        v0 = (N + 1) * KB * t / P
        b2 = ljref.second_virial(t * KB / EPS, 2.5) * SIG ** 3
        v = v0 * (1 + b2 * N / v0)
        assert l == pytest.approx(v ** (1 / 3), rel=6e-3)
        z.append((l - v ** (1 / 3)) / e)
    # each point's standard error (statistical inefficiency of the volume rows) describes its
    # distance from the exact length: 4 sigma, and not a vanishing error (the barostat's
    # correlation makes g > 1; an error that ignored it would be ~sqrt(g) too small)
    assert np.all(g > 1.0)
    assert np.all(np.abs(z) < 4.0), z
    assert np.all(L_err / L > 2e-4) and np.all(L_err / L < 6e-3)
    # and the ideal-gas expansion coefficient 1/(3T) at T0 follows (secant over 60 K: 5% band)
    alpha = s["results"]["alpha_linear_per_K"]
    assert alpha == pytest.approx(1 / (3 * 239.6), rel=0.15)
    assert 0 < s["results"]["alpha_linear_error_per_K"] < 0.15 * alpha



def test_gas_expansion_with_T0_as_a_target(tmp_path):
    """``reference_in_series: false``: T0 is one of the targets (ramp + hold from the reference's
    end, the same history as the others) and the series holds the targets only, in config order;
    the reference tail is reported beside it. The same equation of state as above must hold at
    every point within 4 of its own standard errors (and 0.6 %), and alpha within 15 % of the
    ideal gas's 1/(3 T0)."""
    run_stage("equilibrate", LJ / "gas_equilibrate.yaml", tmp_path / "eq")
    s = run_stage("expansion", LJ / "gas_expansion.yaml", tmp_path / "x", f"input={tmp_path / 'eq'}",
                  "reference_in_series=false", "temperatures_K=[299.5, 239.6, 359.4]", "reference_steps=5000")
    P, N = 8.3894e5, 1000
    with h5py.File(tmp_path / "x" / "data.h5") as h5:
        T, L, L_err = h5["/series/temperature"][:], h5["/series/length"][:], h5["/series/length_error"][:]
        assert h5["/series/target_temperature"][:].tolist() == [299.5, 239.6, 359.4]
        assert not h5["/series"].attrs["reference_in_series"]
    for t, l, e in zip(T, L, L_err):
        v = (N + 1) * KB * t / P
        v *= 1 + ljref.second_virial(t * KB / EPS, 2.5) * SIG ** 3 * N / v
        assert l == pytest.approx(v ** (1 / 3), rel=6e-3)
        assert abs(l - v ** (1 / 3)) < 4 * e
    r = s["results"]
    assert r["n_points"] == 3 and r["reference_in_series"] is False
    assert r["reference_tail"]["temperature_K"] == pytest.approx(239.6, rel=0.02)
    assert r["reference_tail"]["length_error_m"] > 0
    assert r["alpha_linear_per_K"] == pytest.approx(1 / (3 * 239.6), rel=0.15)


def test_lj_liquid_muller_plathe_conductivity(tmp_path):
    """Muller-Plathe rNEMD on the LJ liquid at rho* = 0.6, T* = 1.35, rc = 2.5 (the state of LAMMPS
    examples/KAPPA, whose methods give kappa* ~ 3.3), after the paper's NPT equilibration
    (here at the melted liquid's own pressure, ~37 MPa, so the state stays at rho* ~ 0.6; at
    1 atm this supercritical liquid would boil). A 30k-step run has a statistical error of
    ~8-10%; tolerance 25% (a missing factor 2 in the area, a wrong unit or the wrong gradient
    would all fail it). The block uncertainty: the standard error of the 7 per-block kappa
    (measured 7% of kappa), which must agree with the ratio-of-means estimate (time-averaged
    profile, whole exchanged energy) within 3 standard errors."""
    eq = run_stage("equilibrate", LJ / "liquid_equilibrate.yaml", tmp_path / "eq")
    p0 = eq["results"]["pressure_mean_Pa"]
    s = run_stage("conductivity", LJ / "liquid_conductivity.yaml", tmp_path / "k", f"input={tmp_path / 'eq'}",
                  "npt.enabled=true", f"npt.pressure_Pa={p0:.6g}", "npt.steps=3000", "npt.pdamp_s=2e-12")
    r = s["results"]
    k = r["kappa_W_mK"] / KAPPA_UNIT
    assert k == pytest.approx(3.3, rel=0.25), f"kappa* = {k:.3f}"
    # the NPT segment ran: the box moved and the pressure sits at its target (within 5 standard
    # errors of the 5 block means of its second half, plus 2%)
    npt = r["npt"]
    assert npt["enabled"] and npt["steps"] == 3000
    assert abs(npt["volume_change_fraction"]) > 1e-3
    assert abs(npt["pressure_mean_Pa"] - p0) < 5 * npt["pressure_sem_Pa"] + 0.02 * abs(p0)
    assert npt["temperature_mean_K"] == pytest.approx(161.73, rel=0.02)
    assert "fix npt all npt temp 161.73 161.73" in (tmp_path / "k" / "work" / "npt" / "run.p0.in").read_text()
    # the exchange ran in the NPT's final box
    assert r["lz_m"] * r["area_m2"] == pytest.approx(npt["volume_final_m3"], rel=1e-6)
    # block uncertainty: reported, the standard error of the blocks, sensible in size
    n = r["kappa_blocks_used"]
    assert n == 7 and len(r["kappa_blocks_W_mK"]) == n
    assert r["kappa_sem_W_mK"] == pytest.approx(np.std(r["kappa_blocks_W_mK"], ddof=1) / np.sqrt(n), rel=1e-9)
    assert 0.01 < r["kappa_sem_W_mK"] / r["kappa_W_mK"] < 0.15
    assert abs(r["kappa_mean_profile_W_mK"] - r["kappa_W_mK"]) < 3 * r["kappa_sem_W_mK"]
    # slab temperature difference and the fit region (20 slabs, 1 bin excluded beside each slab)
    assert r["slab_temperature_difference_K"] > 10.0 and 0 < r["slab_temperature_difference_sem_K"] < 0.2 * r["slab_temperature_difference_K"]
    assert r["hot_slab_temperature_K"] - r["cold_slab_temperature_K"] == pytest.approx(r["slab_temperature_difference_K"], rel=1e-9)
    fr = r["fit_region"]
    assert fr["bins_first_half"] == [2, 8] and fr["bins_second_half"] == [12, 18]
    assert fr["r2_first_half"] > 0.95 and fr["r2_second_half"] > 0.95
    with h5py.File(tmp_path / "k" / "data.h5") as h5:
        T = h5["/profile/temperature"][:]
        assert h5["/blocks/kappa"].attrs["unit"] == "W/(m K)" and len(h5["/blocks/kappa"]) == n
    assert T[len(T) // 2] - T[0] > 10.0


def test_equilibrate_resumes_inside_a_segment(tmp_path):
    """Interrupt after a checkpoint (simulated: drop the finished-segment files), re-run: the
    segment continues from the newest checkpoint with ``run N upto`` and the trace stays
    continuous with every step once."""
    out = tmp_path / "eq"
    cfg = LJ / "gas_equilibrate.yaml"
    first = run_stage("equilibrate", cfg, out, "run.restart_every=300")
    work = out / "work"
    ckpts = sorted((work / "ckpt").glob("seg0.*.restart"))
    assert [c.name for c in ckpts] == ["seg0.900.restart"]
    for f in ["seg0.info", "seg0.restart", "seg0.data", "summary.json"]:
        (work / f if f != "summary.json" else out / f).unlink()
    second = run_stage("equilibrate", cfg, out, "run.restart_every=300")
    log = (work / "seg0.p1.log").read_text()
    assert "read_restart ckpt/seg0.900.restart" in log and "run 1000 upto start 0 stop 1000" in log
    with h5py.File(out / "data.h5") as h5:
        step = h5["/trace/step"][:]
    assert step.tolist() == list(range(0, 1001, 100))
    assert second["results"]["density_mean_kg_m3"] == pytest.approx(first["results"]["density_mean_kg_m3"], rel=1e-3)


def test_executors_give_identical_runs(fcc):
    """Serial, process pool and Dask (LocalCluster) run the same LAMMPS inputs: identical curves."""
    root, eq = fcc
    curves = {}
    for kind in ("serial", "process", "dask"):
        out = root / f"tensile_{kind}"
        run_stage("tensile", LJ / "fcc_tensile.yaml", out, f"input={root / 'eq'}", f"run.executor.kind={kind}",
                  "run.executor.workers=2", "steps=100")
        with h5py.File(out / "data.h5") as h5:
            curves[kind] = (h5["/seeds/seed_1/stress_xx"][:], h5["/seeds/seed_2/stress_xx"][:])
    for kind in ("process", "dask"):
        for a, b in zip(curves["serial"], curves[kind]):
            assert np.array_equal(a, b), kind


def test_mpi_launcher_and_lmp_engine_agree(fcc):
    """The same tensile input on 2 MPI ranks (mpiexec from the mpich wheel, Python module on
    MPI_COMM_WORLD) and through the wheel's lmp executable: same curve as 1 rank (the near-0 K
    crystal is not chaotic over 100 steps; only summation order differs -> 1e-6 relative)."""
    root, eq = fcc
    curves = []
    for sets in ([], ['run.launcher=[mpiexec, -np, "2"]'], ["run.engine=lmp"]):
        out = root / f"tensile_mpi_{len(curves)}"
        run_stage("tensile", LJ / "fcc_tensile.yaml", out, f"input={root / 'eq'}", "run.executor.kind=serial",
                  "seeds=[1]", "steps=100", *sets)
        with h5py.File(out / "data.h5") as h5:
            curves.append(h5["/seeds/seed_1/stress_xx"][:])
        if sets and "launcher" in sets[0]:
            assert "1 by 1 by 2 MPI processor grid" in (out / "work" / "seed_1" / "run.p0.log").read_text()
    scale = np.max(np.abs(curves[0]))
    for c in curves[1:]:
        assert np.max(np.abs(c - curves[0])) < 1e-6 * scale


@pytest.mark.md_long
def test_lj_liquid_conductivity_long_run(tmp_path):
    """Same state, 4x longer production (~4 min on a quiet core, so not in CI): 12% tolerance."""
    run_stage("equilibrate", LJ / "liquid_equilibrate.yaml", tmp_path / "eq")
    s = run_stage("conductivity", LJ / "liquid_conductivity.yaml", tmp_path / "k", f"input={tmp_path / 'eq'}",
                  "production_steps=120000", "block_steps=6000", "discard_fraction=0.1")
    k = s["results"]["kappa_W_mK"] / KAPPA_UNIT
    assert k == pytest.approx(3.3, rel=0.12), f"kappa* = {k:.3f}"


def test_resume_never_reuses_a_run_made_by_another_input(fcc):
    """Finished seeds are reused on a re-run only when their LAMMPS input is identical."""
    root, eq = fcc
    out = root / "tensile_reuse"
    a = run_stage("tensile", LJ / "fcc_tensile.yaml", out, f"input={root / 'eq'}", "seeds=[1]", "steps=100")
    (out / "summary.json").unlink()
    b = run_stage("tensile", LJ / "fcc_tensile.yaml", out, f"input={root / 'eq'}", "seeds=[1]", "steps=200")
    assert b["results"]["max_strain"] == pytest.approx(2 * a["results"]["max_strain"] + 1e10 * 1e-14, rel=1e-3)


def test_equilibrate_resume_refuses_a_changed_finished_segment(tmp_path):
    out = tmp_path / "eq"
    run_stage("equilibrate", LJ / "gas_equilibrate.yaml", out)
    (out / "summary.json").unlink()
    from .conftest import mdsph

    msg = mdsph("equilibrate", LJ / "gas_equilibrate.yaml", "--out", out, "--quiet", "--set",
                "segments.0.temperature_K=300", expect=2)
    assert "segments.0" in msg and "other settings" in msg and "Traceback" not in msg


def test_fcc_uniaxial_stress_gives_E_and_nu_of_the_lattice_sums(fcc):
    """Uniaxial stress along [100] (x deformed, y and z at 0 Pa through a Berendsen barostat) of
    the fcc crystal at 0.01 K against the static lattice sums.

    Reference: for each eps_xx the lateral strain eps_yy = eps_zz with sigma_yy = 0 and the
    sigma_xx there (``ljref.uniaxial_stress_path``); its eps -> 0 slopes are the closed forms
    E = (C11 - C12)(C11 + 2 C12)/(C11 + C12) and nu = C12/(C11 + C12) of the lattice-sum C11, C12
    (checked here to 0.5%). Over the 0..1% window the crystal is already nonlinear (the window
    slopes of the reference path differ from the closed forms by ~2% in E and ~5% in nu), so the
    stage's window slopes are compared with the reference path's window slopes: 1%. The
    Berendsen lag of the lateral box (~ nu rate tau = 4e-5) and its start-up transient (the
    first ~0.2% strain) bound the pointwise lateral-strain error: 2e-4 after 0.5% strain."""
    root, eq = fcc
    s = run_stage("tensile", LJ / "fcc_tensile_stress.yaml", root / "tensile_stress", f"input={root / 'eq'}")
    r = s["results"]
    assert r["mode"] == "uniaxial_stress"
    # the whole-run isotropic Hooke fit is reported per seed (a cubic crystal is not isotropic:
    # only its presence and its form are checked here; its accuracy: tests/fit/test_fit_functions.py)
    iso = r["isotropic_fit_seeds"]["seed_1"]
    assert iso is not None and iso["ols"]["n_blocks"] == 10 and np.isfinite(iso["ols"]["youngs_modulus_Pa"])
    assert iso["instrumental"]["instrument_lag_rows"] >= 1
    a = eq["results"]["final_box_m"][0] / 4 / SIG
    c11, c12 = ljref.cubic_elastic_constants(a, 2.5)
    E0, nu0 = ljref.uniaxial_stress_moduli(c11, c12)
    with h5py.File(root / "tensile_stress" / "data.h5") as h5:
        e, sig = h5["/average/strain"][:], h5["/average/stress_xx"][:]
        lat = h5["/average/strain_lateral"][:]
        eyy, ezz = h5["/seeds/seed_1/strain_yy"][:], h5["/seeds/seed_1/strain_zz"][:]
        assert h5["/seeds/seed_1/strain_yy"].attrs["unit"] == "1"
        assert h5["/"].attrs["mode"] == "uniaxial_stress"
    assert e.max() > 0.035
    ref_lat, ref_sig = ljref.uniaxial_stress_path(a, e, 2.5)
    ref_sig = ref_sig * P_UNIT
    # the closed forms are the reference path's eps -> 0 limit
    tiny = np.linspace(0, 1e-3, 6)
    tl, ts = ljref.uniaxial_stress_path(a, tiny, 2.5)
    assert np.polyfit(tiny, ts, 1)[0] == pytest.approx(E0, rel=5e-3)
    assert -np.polyfit(tiny, tl, 1)[0] == pytest.approx(nu0, rel=5e-3)
    # pointwise along the path, after the barostat's start-up transient; lj/cut without shift
    # makes sigma_xx jump where a neighbour shell crosses rc (near 2.4% strain), and the MD
    # crosses it slightly later and relaxes to the new path over ~5 rows (measured: back within
    # 1e5 Pa after 6 rows): rows from just before a jump of the reference to 8 after are left out
    step = np.abs(np.diff(ref_sig))
    jump = np.flatnonzero(step > 3 * np.median(step))
    near_jump = np.zeros(e.size, bool)
    for j in jump:
        near_jump[max(0, j - 2):j + 9] = True
    assert 1 <= len(jump) <= 2 and near_jump.sum() <= 22
    late = (e >= 0.005) & ~near_jump
    assert np.max(np.abs(sig[late] - ref_sig[late])) < 0.01 * np.max(np.abs(ref_sig))
    assert np.max(np.abs(lat[late] - ref_lat[late])) < 2e-4
    # cubic symmetry: y and z contract alike (independent barostats: ~1e-6 apart, 8e-6 at the jump)
    assert np.max(np.abs(eyy - ezz)) < 2e-5 and np.max(np.abs(eyy - ezz)[late]) < 5e-6
    # the stage's window slopes vs the reference path's window slopes
    w = e <= r["small_strain_max"]
    assert r["youngs_modulus_Pa"] == pytest.approx(np.polyfit(e[w], ref_sig[w], 1)[0], rel=0.01)
    assert r["poisson_ratio"] == pytest.approx(-np.polyfit(e[w], ref_lat[w], 1)[0], rel=0.01)
    # and, loosely, the 0 K closed forms (window nonlinearity, see above)
    assert r["youngs_modulus_Pa"] == pytest.approx(E0 * P_UNIT, rel=0.04)
    assert r["poisson_ratio"] == pytest.approx(nu0, rel=0.08)
    # the lateral faces are free: |mean sigma_yy| far below sigma_xx
    assert abs(r["lateral_pressure_mean_Pa"]) < 2e-3 * np.max(np.abs(ref_sig))
    # E < C11: uniaxial stress is softer than the paper's uniaxial strain
    assert r["youngs_modulus_Pa"] < 0.7 * c11 * P_UNIT


def test_fcc_uniaxial_stress_nose_hoover_runs(fcc):
    """The Nose-Hoover variant (fix nph on y and z, couple none, with fix deform on x) at 20 K,
    where its barostat mass is finite: the lateral stress averages to ~0 and nu is near the
    lattice-sum value (20 K is T* = 0.17: thermal softening and barostat oscillations; 15%)."""
    root, eq = fcc
    s = run_stage("tensile", LJ / "fcc_tensile_stress.yaml", root / "tensile_nh", f"input={root / 'eq'}",
                  "temperature_K=20", "lateral.kind=nose_hoover", "lateral.pdamp_s=2e-12", "steps=4000",
                  "strain_rate_per_s=1e9")
    r = s["results"]
    text = (root / "tensile_nh" / "work" / "seed_1" / "run.p0.in").read_text()
    assert "fix ens all nph y 0 0 2000 z 0 0 2000 couple none" in text and "deform 1 x erate" in text
    a = eq["results"]["final_box_m"][0] / 4 / SIG
    _, nu0 = ljref.uniaxial_stress_moduli(*ljref.cubic_elastic_constants(a, 2.5))
    assert r["poisson_ratio"] == pytest.approx(nu0, rel=0.15)
    assert abs(r["lateral_pressure_mean_Pa"]) < 2e-3 * r["youngs_modulus_Pa"] * r["max_strain"]


def test_reference_in_series_false_needs_T0_among_the_targets(tmp_path):
    """Without T0 among the targets the series would have no T0 point: one message naming the
    file and the key, exit 2, nothing written (checked before any MD runs)."""
    out = tmp_path / "x"
    msg = mdsph("expansion", LJ / "gas_expansion.yaml", "--out", out, "--quiet",
                "--set", "reference_in_series=false", expect=2)
    assert "gas_expansion.yaml" in msg and "key 'temperatures_K'" in msg
    assert "temperatures_K must list the reference temperature 239.6 K" in msg
    assert "Traceback" not in msg and not out.exists()
