"""The paper's thermal benchmarks (Sec. 4.1, 4.2) against the analytical series.

Tolerances: the issue's floor is 0.3 K for the default scheme at paper resolution. The
`paper` (plain) Laplacian is checked against the errors LAMMPS's pair sph/heatconduction
gives on the same plate (1.27, 1.16, 1.29, 1.90 K at 10, 100, 300, 500 s, measured on this
machine kind, shared/notes/measured-facts.md): it is the same discrete sum, so it must land
within 0.1 K of those (the time steps differ: LAMMPS ran at dt = 1/14 s).
"""
import numpy as np
import pytest

from mdsph.config import validate
from sphsolver.scene import Scene
from sphsolver.simulate import run_scene

TIMES = [10.0, 100.0, 300.0, 500.0]


def run(scene_dict, tmp_path, name="run", **overrides):
    d = scene_dict
    for key, val in overrides.items():
        node = d
        parts = key.split("__")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = val
    d["output_vtu"] = False
    scene = validate(Scene, d, "<test>")
    out = tmp_path / name
    out.mkdir()
    return run_scene(scene, out, quiet=True)["results"]


def errors(results, probe):
    return [e["max_abs_temperature_error_K"] for e in results["errors_vs_reference"][probe]]


def test_plate_default_scheme_within_0p3K(plate_scene, tmp_path):
    res = run(plate_scene, tmp_path)
    errs = errors(res, "midline")
    assert len(errs) == 4
    assert max(errs) <= 0.3, errs
    # the free (adiabatic) edge follows the same 1D solution: no free-edge bias
    assert max(errors(res, "bottom_edge")) <= 0.3


def test_plate_paper_scheme_reproduces_lammps_errors(plate_scene, tmp_path):
    res = run(plate_scene, tmp_path, numerics__laplacian="paper")
    errs = errors(res, "midline")
    lammps = [1.27, 1.16, 1.29, 1.90]
    np.testing.assert_allclose(errs, lammps, atol=0.1)


def test_rod_default_scheme_within_0p3K(rod_scene, tmp_path):
    res = run(rod_scene, tmp_path)
    assert max(errors(res, "axis")) <= 0.3


def test_refinement_at_fixed_h_over_dx_is_second_order(plate_scene, tmp_path):
    """Halving dx (h/dx = 1.8, dt at the same fraction of its limit) must cut the error by
    >= 2.5x (second order gives 4x)."""
    errs = []
    for dx in (0.02, 0.01, 0.005):
        sc = {**plate_scene, "resolution": {"dx": dx, "h_over_dx": 1.8},
              "time": {**plate_scene["time"], "end": 100.0, "outputs": [10.0, 100.0]}}
        sc["analysis"] = {**plate_scene["analysis"], "plot_probes": []}
        sc["probes"] = [{"name": "midline", "kind": "line", "start": [0.0, 0.24], "end": [2.0, 0.24],
                         "tolerance": 0.6 * dx}]
        sc["bodies"] = [{**plate_scene["bodies"][0], "box": {"lower": [0.0, 0.0], "upper": [2.0, 0.48]}}]
        res = run(sc, tmp_path, name=f"dx{dx}")
        errs.append(errors(res, "midline"))
    errs = np.array(errs)
    ratios = errs[:-1] / errs[1:]
    assert np.all(ratios >= 2.5), (errs, ratios)


def test_explicit_and_implicit_agree(plate_scene, tmp_path):
    """Both integrate the same semi-discrete system: they differ only by time error. The
    explicit run at half its limit and Crank-Nicolson with 20 graded steps per output agree to
    0.06 K (each is within ~0.05 K of the series)."""
    import h5py

    res_e = run(plate_scene, tmp_path, name="exp", time__dt_fraction=0.5)   # the scene runs at 0.9
    res_i = run(plate_scene, tmp_path, name="imp", time__integrator="implicit",
                time__implicit_steps_per_output=20)
    assert max(errors(res_i, "midline")) <= 0.3
    with h5py.File(tmp_path / "exp" / "particles.h5") as fe, h5py.File(tmp_path / "imp" / "particles.h5") as fi:
        te = fe["particles/all/temperature/value"][...]
        ti = fi["particles/all/temperature/value"][...]
        np.testing.assert_array_equal(fe["particles/all/temperature/time"][...], [0.0, *TIMES])
    assert np.max(np.abs(te - ti)) <= 0.06
