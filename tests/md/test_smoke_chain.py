"""The five smoke configs chained through the CLI on the 396-atom ReaxFF unit: artefact layouts
(docs/artefacts.md), unit conversions, refusals of wrong inputs, resume. ~1.5 min on 1 core."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from .conftest import CONFIGS, mdsph, run_stage

AVOGADRO = 6.02214076e23


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    root = tmp_path_factory.mktemp("md_smoke")
    eq = root / "equilibrate"
    out = {"equilibrate": run_stage("equilibrate", CONFIGS / "equilibrate_smoke.yaml", eq)}
    for stage in ("tensile", "bulk", "conductivity", "expansion"):
        out[stage] = run_stage(stage, CONFIGS / f"{stage}_smoke.yaml", root / stage, f"input={eq}")
    out["root"] = root
    return out


def _units(path: Path) -> dict[str, str]:
    units = {}
    with h5py.File(path) as h5:
        h5.visititems(lambda n, o: units.__setitem__("/" + n, o.attrs["unit"]) if isinstance(o, h5py.Dataset) else None)
    return units


def _common(summary: dict, stage: str):
    assert summary["schema"] == f"mdsph.{stage}" and summary["status"] == "complete"
    r = summary["results"]
    for key in ("n_atoms", "timestep_s", "smoke", "force_field"):
        assert key in r
    assert r["n_atoms"] == 396 and r["smoke"] is True and "ReaxFF" in r["force_field"]


def test_equilibrate_artefact(chain):
    s = chain["equilibrate"]
    _common(s, "equilibrate")
    d = chain["root"] / "equilibrate"
    u = _units(d / "data.h5")
    for name, unit in {"step": "1", "time": "s", "temperature": "K", "pressure": "Pa", "density": "kg/m^3",
                       "volume": "m^3", "lx": "m", "ly": "m", "lz": "m", "segment": "1"}.items():
        assert u[f"/trace/{name}"] == unit
    for f in ("final.data", "final.restart", "plots/density.png"):
        assert (d / f).is_file()
    r = s["results"]
    # C222H108N18O48: 222*12.011 + 108*1.008 + 18*14.007 + 48*15.999 g/mol
    assert r["mass_kg"] == pytest.approx((222 * 12.011 + 108 * 1.008 + 18 * 14.007 + 48 * 15.999) * 1e-3 / AVOGADRO, rel=1e-6)
    assert r["structure"]["formula"] == "C222H108N18O48"
    assert r["structure"]["closest_image_contact_m"] >= 2.5e-10
    with h5py.File(d / "data.h5") as h5:
        rho, vol, seg = h5["/trace/density"][:], h5["/trace/volume"][:], h5["/trace/segment"][:]
        lx, ly, lz = h5["/trace/lx"][:], h5["/trace/ly"][:], h5["/trace/lz"][:]
        step = h5["/trace/step"][:]
    # LAMMPS' density (g/cm^3 -> kg/m^3) must equal our mass / volume (m^3): checks both conversions
    assert np.allclose(rho, r["mass_kg"] / vol, rtol=1e-5)
    assert np.allclose(vol, lx * ly * lz, rtol=1e-5)
    assert np.all(np.diff(step) > 0) and sorted(set(seg.tolist())) == [0, 1, 2, 3]
    assert step[-1] == 400
    tail = rho[seg == 3][-5:]
    assert r["density_mean_kg_m3"] == pytest.approx(tail.mean(), rel=1e-9)
    # final state read back with MDAnalysis: same atoms, same density, no overlapping atoms
    chk = r["final_structure_check"]
    assert chk["n_atoms"] == 396 and chk["density_kg_m3"] == pytest.approx(rho[-1], rel=1e-4)
    assert chk["closest_pair_m"] > 0.9e-10
    assert {p["sha256"] for p in s["files"]} and any(i["path"].endswith("ffield.reax.lg") for i in s["inputs"])


def test_tensile_artefact(chain):
    s = chain["tensile"]
    _common(s, "tensile")
    d = chain["root"] / "tensile"
    u = _units(d / "data.h5")
    for k in (101, 202):
        assert u[f"/seeds/seed_{k}/strain"] == "1" and u[f"/seeds/seed_{k}/stress_xx"] == "Pa"
        assert u[f"/seeds/seed_{k}/time"] == "s"
    assert u["/average/stress_xx_std"] == "Pa"
    with h5py.File(d / "data.h5") as h5:
        assert h5["/seeds/seed_202"].attrs["seed"] == 202
        a, b = h5["/seeds/seed_101/stress_xx"][:], h5["/seeds/seed_202/stress_xx"][:]
        m = h5["/average/stress_xx"][:]
    assert not np.allclose(a, b)                       # independent seeds differ
    assert np.allclose(m, (a + b) / 2)
    r = s["results"]
    # strain of the last row: rate * dt * (steps - 1) (stress is evaluated before the box update)
    assert r["max_strain"] == pytest.approx(2e11 * 2.5e-16 * 199, rel=1e-5)
    assert r["n_seeds"] == 2 and r["strain_rate_per_s"] == 2e11
    assert (d / "plots" / "stress_strain.png").is_file()
    assert s["inputs"][0]["schema"] == "mdsph.equilibrate"


def test_bulk_artefact(chain):
    s = chain["bulk"]
    _common(s, "bulk")
    d = chain["root"] / "bulk"
    u = _units(d / "data.h5")
    assert u["/average/volumetric_strain"] == "1" and u["/average/pressure"] == "Pa"
    assert u["/average/pressure_std"] == "Pa" and u["/seeds/seed_101/pressure"] == "Pa"
    assert 0.025 <= s["results"]["max_volumetric_strain"] < 0.0265
    assert (d / "plots" / "pressure_volume.png").is_file()
    # the modulus the summary reports is K = -dP/d(dV/V) of the stored curves: refit independently
    r = s["results"]
    with h5py.File(d / "data.h5") as h5:
        ev, p = h5["/average/volumetric_strain"][:], h5["/average/pressure"][:]
        seeds = {n: (g["volumetric_strain"][:], g["pressure"][:]) for n, g in h5["/seeds"].items()}
    assert np.isfinite(r["bulk_modulus_linear_Pa"])
    assert r["bulk_modulus_linear_Pa"] == pytest.approx(-np.polyfit(ev, p, 1)[0], rel=1e-6)
    k_seeds = [-np.polyfit(e, q, 1)[0] for e, q in seeds.values()]
    assert sorted(r["bulk_modulus_seeds_Pa"]) == pytest.approx(sorted(k_seeds), rel=1e-6)
    assert r["bulk_modulus_seed_std_Pa"] == pytest.approx(np.std(k_seeds, ddof=1), rel=1e-6)


def test_conductivity_artefact(chain):
    s = chain["conductivity"]
    _common(s, "conductivity")
    d = chain["root"] / "conductivity"
    u = _units(d / "data.h5")
    assert u["/profile/z"] == "m" and u["/profile/temperature"] == "K"
    assert u["/exchange/time"] == "s" and u["/exchange/cumulative_energy"] == "J"
    r = s["results"]
    box = chain["equilibrate"]["results"]["final_box_m"]
    with h5py.File(d / "data.h5") as h5:
        assert h5["/profile"].attrs["area"] == pytest.approx(box[0] * box[1], rel=1e-6)
        assert h5["/profile"].attrs["lz"] == pytest.approx(box[2], rel=1e-6)
        T = h5["/profile/temperature"][:]
    assert np.isfinite(r["kappa_W_mK"]) and r["kappa_W_mK"] > 0 and r["kappa_std_W_mK"] >= 0
    assert r["n_slabs"] % 2 == 0 and len(T) == r["n_slabs"]
    # Muller-Plathe: the middle slab is the hot one
    assert T[len(T) // 2] > T[0]


def test_expansion_artefact(chain):
    s = chain["expansion"]
    _common(s, "expansion")
    d = chain["root"] / "expansion"
    u = _units(d / "data.h5")
    for k in ("target_temperature", "temperature"):
        assert u[f"/series/{k}"] == "K"
    for k in ("length", "length_x", "length_y", "length_z"):
        assert u[f"/series/{k}"] == "m"
    with h5py.File(d / "data.h5") as h5:
        assert h5["/series"].attrs["reference_temperature"] == 300.0
        assert h5["/series/target_temperature"][:].tolist() == [300.0, 330.0, 360.0, 390.0]
    assert s["results"]["n_points"] == 4 and s["results"]["reference_temperature_K"] == 300.0


def test_wrong_inputs_are_refused_with_one_message(chain, tmp_path):
    root = chain["root"]
    out = mdsph("tensile", CONFIGS / "tensile_smoke.yaml", "--out", tmp_path / "t", "--set",
                f"input={root / 'bulk'}", expect=2)
    assert "mdsph.bulk" in out and "expected mdsph.equilibrate" in out and "Traceback" not in out
    out = mdsph("bulk", CONFIGS / "bulk_smoke.yaml", "--out", tmp_path / "b", "--set",
                f"input={tmp_path / 'nowhere'}", expect=2)
    assert "artefact not found" in out and "Traceback" not in out
    out = mdsph("conductivity", CONFIGS / "conductivity_smoke.yaml", "--out", tmp_path / "c", "--set",
                "n_slabs=7", expect=2)
    assert "n_slabs" in out and "even" in out
    out = mdsph("equilibrate", CONFIGS / "equilibrate_smoke.yaml", "--out", tmp_path / "e", "--set",
                "segments.0.ensemble=npx", expect=2)
    assert "segments.0.ensemble" in out and "Traceback" not in out
    # an equilibrate artefact whose final.data was changed afterwards
    bad = tmp_path / "eq_copy"
    shutil.copytree(root / "equilibrate", bad)
    with open(bad / "final.data", "a") as fh:
        fh.write("\n")
    out = mdsph("expansion", CONFIGS / "expansion_smoke.yaml", "--out", tmp_path / "x", "--set",
                f"input={bad}", expect=2)
    assert "sha256 mismatch" in out


def test_rerun_of_a_finished_stage_needs_force(chain):
    out = mdsph("tensile", CONFIGS / "tensile_smoke.yaml", "--out", chain["root"] / "tensile", "--set",
                f"input={chain['root'] / 'equilibrate'}", expect=2)
    assert "--force" in out
