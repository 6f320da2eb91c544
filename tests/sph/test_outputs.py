"""What ParaView and H5MD tools read: particles.h5 against the H5MD 1.1 specification
(mdsph.h5md.check_h5md), step = integration step, units on every element, static fields
written once; the VTU stress as a named 6-component symmetric tensor in VTK's order with its
principal values and von Mises, reference points + displacement, read back with meshio."""
import copy
import math

import h5py
import meshio
import numpy as np
import pytest

from conftest import CONFIGS, load_yaml
from mdsph.config import validate
from mdsph.h5md import check_h5md, element
from sphsolver.output import STRESS_COMPONENTS, unit_suffix
from sphsolver.scene import Scene
from sphsolver.simulate import run_scene


def _coupled(dim=2, n=9, L=0.08, end=4e-5):
    dx = L / (n - 1)
    hi = [L, 0.5 * L, 0.5 * L][:dim]
    d = {
        "name": "tensor", "dimension": dim, "resolution": {"dx": dx, "h_over_dx": 1.8},
        "physics": ["thermal", "mechanical"],
        "materials": {"m": {"density": 2700.0, "specific_heat": 900.0, "conductivity": 200.0,
                            "youngs_modulus": 70e9, "poisson_ratio": 0.3, "thermal_expansion": 2e-5}},
        "bodies": [{"name": "b", "material": "m", "box": {"lower": [0.0] * dim, "upper": hi},
                    "initial_temperature": 350.0, "reference_temperature": 300.0}],
        "time": {"end": end, "outputs": [end / 2]},
        "output_vtu": True,
        "analysis": {"field_snapshots": dim == 2},
    }
    return validate(Scene, d, "<test>")


@pytest.fixture(scope="module")
def coupled_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("coupled")
    res = run_scene(_coupled(), out, quiet=True)["results"]
    return out, res


@pytest.fixture(scope="module")
def thermal_run(tmp_path_factory):
    d = copy.deepcopy(load_yaml(CONFIGS / "sph" / "plate2d_heat.yaml"))
    d["resolution"] = {"dx": 0.05, "h_over_dx": 1.8}
    d["time"] = {**d["time"], "end": 20.0, "outputs": [5.0, 10.0]}
    out = tmp_path_factory.mktemp("thermal")
    res = run_scene(validate(Scene, d, "<test>"), out, quiet=True)["results"]
    return out, res


@pytest.fixture(scope="module")
def implicit_run(tmp_path_factory):
    d = copy.deepcopy(load_yaml(CONFIGS / "sph" / "plate2d_heat.yaml"))
    d["resolution"] = {"dx": 0.05, "h_over_dx": 1.8}
    d["time"] = {**d["time"], "end": 20.0, "outputs": [5.0, 10.0], "integrator": "implicit"}
    out = tmp_path_factory.mktemp("implicit")
    res = run_scene(validate(Scene, d, "<test>"), out, quiet=True)["results"]
    return out, res


@pytest.mark.parametrize("which", ["thermal_run", "implicit_run", "coupled_run"])
def test_particles_h5_passes_the_h5md_check(which, request):
    out, res = request.getfixturevalue(which)
    assert check_h5md(out / "particles.h5") == []
    with h5py.File(out / "particles.h5") as f:
        part = f["particles/all"]
        T = part["temperature"]
        # step: the integration step of each output (last = the run's step count), time in s
        assert T["step"][0] == 0 and T["step"][-1] == res["steps"]
        assert np.all(np.diff(T["step"][...]) > 0) and len(set(T["step"][...])) == T["step"].shape[0]
        assert T["time"].attrs["unit"] == b"s" and T["value"].attrs["unit"] == b"K"
        # static fields: written once as plain datasets
        for name in ("initial_position", "material_id", "body_id", "fixed_temperature"):
            assert isinstance(part[name], h5py.Dataset), name
            assert "unit" in part[name].attrs
        np.testing.assert_array_equal(element(part, "initial_position"), part["position/value"][0])
        assert f["h5md/modules/units"].attrs["system"] == b"SI"
        assert int(f["parameters"].attrs["mdsph_layout"]) == 2
        # probes and observables share the particle steps
        mid = next(iter(f["observables/probes"].values())) if "observables/probes" in f else None
        if mid is not None:
            np.testing.assert_array_equal(mid["temperature/step"][...], T["step"][...])


def test_the_checker_catches_what_the_spec_forbids(thermal_run, tmp_path):
    """The check can fail: a missing unit, a step of the wrong length, a decreasing step,
    a bad version and a box without dimension are each reported."""
    import shutil

    src, _ = thermal_run
    bad = tmp_path / "bad.h5"
    shutil.copy(src / "particles.h5", bad)
    with h5py.File(bad, "a") as f:
        del f["particles/all/temperature/value"].attrs["unit"]
        st = f["particles/all/position/step"]
        st.resize((st.shape[0] - 1,))
        s2 = f["observables/energy/thermal_energy_J/step"]
        s2[...] = s2[...][::-1]
        f["h5md"].attrs["version"] = np.array([2, 0], dtype=np.int32)
        del f["particles/all/box"].attrs["dimension"]
        f.create_group("extra")
    problems = "\n".join(check_h5md(bad))
    for frag in ("temperature/value: no unit", "position/step: ", "thermal_energy_J/step: not strictly increasing",
                 "version must be integer [1, 1]", "box: attribute dimension", "/extra: not an H5MD root"):
        assert frag in problems, (frag, problems)


def test_stress_component_order_is_stored(coupled_run):
    out, _ = coupled_run
    with h5py.File(out / "particles.h5") as f:
        v = f["particles/all/stress/value"]
        assert [c.decode() for c in v.attrs["components"]] == STRESS_COMPONENTS[2] == ["xx", "yy", "zz", "xy"]
        assert v.attrs["unit"] == b"Pa" and v.shape[-1] == 4
        assert "constrained_thermal_stress" in f["particles/all"] and "thermal_stress" not in f["particles/all"]


def test_vtu_tensor_principal_von_mises_and_reference_points(coupled_run):
    out, _ = coupled_run
    pvd = (out / "tensor.pvd").read_text()
    files = [line.split('file="')[1].split('"')[0] for line in pvd.splitlines() if "file=" in line]
    assert len(files) == 3
    mesh = meshio.read(out / files[-1])
    pd = mesh.point_data
    sig = pd["stress_Pa"]
    assert sig.shape == (mesh.points.shape[0], 6)
    raw = (out / files[-1]).read_text()
    assert 'Name="stress_Pa" ComponentName0="XX" ComponentName1="YY" ComponentName2="ZZ" ' \
           'ComponentName3="XY" ComponentName4="YZ" ComponentName5="XZ"' in raw
    with h5py.File(out / "particles.h5") as f:
        h = f["particles/all/stress/value"][-1]
        x0 = f["particles/all/initial_position"][()]
        u = f["particles/all/displacement/value"][-1]
        xt = f["particles/all/position/value"][-1]
        vm = f["particles/all/von_mises_stress/value"][-1]
        mech = f["particles/all/mechanical"][()].astype(bool)
    # VTK order XX YY ZZ XY YZ XZ; the plane-strain run has no YZ, XZ
    np.testing.assert_allclose(sig[:, :4], h)
    np.testing.assert_array_equal(sig[:, 4:], 0.0)
    assert np.abs(sig[:, 3]).max() > 0 and np.abs(sig).max() > 1e3        # a real, non-trivial stress
    # principal stresses: eigenvalues of the tensor, max >= mid >= min, trace preserved
    p = pd["principal_stress_Pa"]
    assert np.all(p[:, 0] >= p[:, 1] - 1e-6 * np.abs(p).max()) and np.all(p[:, 1] >= p[:, 2] - 1e-6 * np.abs(p).max())
    np.testing.assert_allclose(p.sum(axis=1), sig[:, :3].sum(axis=1), rtol=1e-9, atol=1e-6 * np.abs(sig).max())
    # von Mises from the principal values of the (total) tensor: the deviatoric part is the same
    vm_p = np.sqrt(0.5 * ((p[:, 0] - p[:, 1]) ** 2 + (p[:, 1] - p[:, 2]) ** 2 + (p[:, 2] - p[:, 0]) ** 2))
    np.testing.assert_allclose(pd["von_mises_stress_Pa"][mech], vm[mech])
    np.testing.assert_allclose(vm_p[mech], vm[mech], rtol=1e-6, atol=1e-6 * vm.max())
    # points: reference positions; displacement moves them to the deformed ones (warp once)
    np.testing.assert_allclose(mesh.points[:, :2], x0)
    np.testing.assert_allclose(mesh.points[:, :2] + pd["displacement_m"][:, :2], xt, rtol=0, atol=1e-12)
    assert np.abs(pd["displacement_m"]).max() > 0
    assert {"temperature_K", "velocity_m_per_s", "density_kg_per_m3", "constrained_thermal_stress_Pa",
            "material_id"} <= set(pd)


def test_unit_suffixes():
    assert [unit_suffix(u) for u in ("K", "m s-1", "kg m-3", "1", "J m-1")] == \
        ["K", "m_per_s", "kg_per_m3", "", "J_per_m"]


def test_3d_stress_in_vtk_order(tmp_path):
    sc = _coupled(dim=3, n=5, L=0.04, end=2e-5)
    sc = sc.model_copy(update={"output_vtu": True})
    run_scene(sc, tmp_path, quiet=True)
    assert check_h5md(tmp_path / "particles.h5") == []
    with h5py.File(tmp_path / "particles.h5") as f:
        v = f["particles/all/stress/value"]
        assert [c.decode() for c in v.attrs["components"]] == ["xx", "yy", "zz", "xy", "yz", "xz"]
        h = v[-1]
    mesh = meshio.read(sorted((tmp_path / "vtu").glob("*.vtu"))[-1])
    np.testing.assert_allclose(mesh.point_data["stress_Pa"], h)
    assert math.isfinite(float(np.abs(h).max()))


def test_vtu_written_at_zlib_level_1_reads_back_exactly_and_meshio_is_left_as_it_was(tmp_path):
    """The VTU writer swaps meshio's zlib for level 1 (speed) only while a file is written: the
    values read back bit for bit, the blocks are standard zlib, and meshio's module is restored
    also when the write fails."""
    import zlib

    from meshio.vtu import _vtu

    from sphsolver.output import VTUSeries

    rng = np.random.default_rng(3)
    x = rng.random((500, 2))
    T = 300.0 + rng.random(500)
    series = VTUSeries(tmp_path, "p")
    series.write(0, 0.0, x, {"temperature": T})
    assert _vtu.zlib is zlib
    back = meshio.read(tmp_path / "vtu" / "p_0000.vtu")
    assert np.array_equal(back.point_data["temperature_K"], T)
    assert np.array_equal(back.points[:, :2], x)
    with pytest.raises(Exception):
        series.write(1, 1.0, x, {"temperature": T[:10]})      # wrong length: meshio refuses
    assert _vtu.zlib is zlib
