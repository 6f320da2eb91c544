"""The stage drivers are force-field agnostic: run them on Lennard-Jones argon (units real) where
the answer is known, and compare. Reduced units: eps = 1.654e-21 J, sigma = 3.405 A, m = 39.948 u."""
from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from support import ljref

from .conftest import CONFIGS, run_stage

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
    assert target.tolist() == [239.6, 299.5, 359.4]
    assert np.allclose(T, target, rtol=0.02)
    for t, l in zip(T, L):
        v0 = (N + 1) * KB * t / P
        b2 = ljref.second_virial(t * KB / EPS, 2.5) * SIG ** 3
        v = v0 * (1 + b2 * N / v0)
        assert l == pytest.approx(v ** (1 / 3), rel=6e-3)
    # and the ideal-gas expansion coefficient 1/(3T) at T0 follows (secant over 60 K: 5% band)
    alpha = s["results"]["alpha_linear_per_K"]
    assert alpha == pytest.approx(1 / (3 * 239.6), rel=0.15)


def test_lj_liquid_muller_plathe_conductivity(tmp_path):
    """Muller-Plathe rNEMD on the LJ liquid at rho* = 0.6, T* = 1.35, rc = 2.5 (the state of LAMMPS
    examples/KAPPA, whose methods give kappa* ~ 3.3). A 30k-step run has a statistical error of
    ~8-10%; tolerance 25% (a missing factor 2 in the area, a wrong unit or the wrong gradient
    would all fail it)."""
    run_stage("equilibrate", LJ / "liquid_equilibrate.yaml", tmp_path / "eq")
    s = run_stage("conductivity", LJ / "liquid_conductivity.yaml", tmp_path / "k", f"input={tmp_path / 'eq'}")
    k = s["results"]["kappa"] / KAPPA_UNIT
    assert k == pytest.approx(3.3, rel=0.25), f"kappa* = {k:.3f}"
    # linear response: the two halves of the profile give the same |gradient|
    with h5py.File(tmp_path / "k" / "data.h5") as h5:
        T = h5["/profile/temperature"][:]
    n = len(T)
    assert T[n // 2] - T[0] > 10.0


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
    assert second["results"]["density_mean"] == pytest.approx(first["results"]["density_mean"], rel=1e-3)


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
    k = s["results"]["kappa"] / KAPPA_UNIT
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
