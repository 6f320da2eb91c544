"""Bodies from meshes: closed surfaces (winding number) and volume meshes (point in cell),
transforms, regions by named surface and physical group, clear refusals.

Volume criterion: the particle cells (sphsolver.cells) of a filled body tile the staircase of
lattice cells inside the mesh, so their total differs from the mesh volume by a fraction of
a cell layer over the surface: |V_particles - V_mesh| <= A_surface x dx ("within one dx").
Measured: 0.02 A dx (bracket plate, dx 1 mm), 0.3-0.5 A dx (cylinder).
"""
from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import meshio
import numpy as np
import pytest

from mdsph.errors import ConfigError
from sphsolver.cells import cell_extents, cell_volumes
from sphsolver.geometry_mesh import fill_mesh_body, load_body_mesh, select_mesh_region
from sphsolver.particles import build_particles
from sphsolver.scene import MeshGeometry, Scene

ROOT = Path(__file__).resolve().parents[2]


def _bracket_module():
    spec = importlib.util.spec_from_file_location("make_bracket_mesh", ROOT / "scripts" / "make_bracket_mesh.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def cylinder_surface(radius=1.0, height=2.0, n=48):
    """Closed outward-oriented triangulated cylinder (caps fanned from their centres)."""
    a = 2 * np.pi * np.arange(n) / n
    ring = np.column_stack([radius * np.cos(a), radius * np.sin(a)])
    P = np.concatenate([np.column_stack([ring, np.zeros(n)]), np.column_stack([ring, np.full(n, height)]),
                        [[0, 0, 0], [0, 0, height]]])
    bc, tc = 2 * n, 2 * n + 1
    tris = []
    for i in range(n):
        j = (i + 1) % n
        tris += [[i, j, n + j], [i, n + j, n + i], [bc, j, i], [tc, n + i, n + j]]
    return P, np.array(tris)


def box_surface(lo, hi):
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    P = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], dtype=float)
    quads = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]
    return P, np.array([t for q in quads for t in ([q[0], q[1], q[2]], [q[0], q[2], q[3]])])


def _fill(path, dim, dx, **cfg):
    mesh = load_body_mesh(MeshGeometry(file=path, **cfg), dim, None, "bodies.0.mesh")
    pts = fill_mesh_body(mesh, dx, "<test>", "bodies.0.mesh", "part")
    vol = float(cell_volumes(cell_extents(pts, np.full(len(pts), dx))).sum())
    return mesh, pts, vol


def test_box_stl_gives_exactly_the_box_lattice(tmp_path):
    P, T = box_surface([0.0, 0.0, 0.0], [0.04, 0.03, 0.02])
    path = tmp_path / "box.stl"
    meshio.write(path, meshio.Mesh(P, [("triangle", T)]))
    mesh, pts, vol = _fill(path, 3, 0.005)
    assert mesh.kind == "surface"
    assert pts.shape[0] == 9 * 7 * 5              # points on faces, edges and corners kept
    assert math.isclose(vol, 0.04 * 0.03 * 0.02, rel_tol=1e-12)


@pytest.mark.parametrize("dx", [0.2, 0.1])
def test_closed_surface_fill_within_one_dx_of_mesh_volume(tmp_path, dx):
    P, T = cylinder_surface()
    path = tmp_path / "cyl.stl"
    meshio.write(path, meshio.Mesh(P, [("triangle", T)]))
    mesh, pts, vol = _fill(path, 3, dx, scale=1.0, translate=[0.05, 0.0, 0.0])
    exact_polygon = 0.5 * 48 * math.sin(2 * math.pi / 48) * 2.0   # the 48-gon prism
    assert math.isclose(mesh.measure, exact_polygon, rel_tol=1e-9)
    assert abs(vol - mesh.measure) <= mesh.boundary_measure * dx, (vol, mesh.measure)
    # every particle inside (or on) the cylinder, within round-off
    r = np.hypot(pts[:, 0] - 0.05, pts[:, 1])
    assert r.max() <= 1.0 + 1e-9 and pts[:, 2].min() >= -1e-9 and pts[:, 2].max() <= 2.0 + 1e-9


def test_volume_mesh_fill_and_physical_groups(tmp_path):
    mod = _bracket_module()
    m = mod.part_mesh(0.0, 6.0, 3)
    path = tmp_path / "plate.msh"
    meshio.write(path, m, file_format="gmsh22", binary=False)
    dx = 1e-3
    mesh, pts, vol = _fill(path, 3, dx, scale=1e-3)
    assert mesh.kind == "volume"
    assert set(mesh.named_surfaces) >= {"all", "top", "bottom", "hole", "sides"}
    assert abs(vol - mesh.measure) <= mesh.boundary_measure * dx, (vol, mesh.measure)
    # region by physical group: the hole's surface -> particles at the hole wall, normals inward
    # to the hole axis (outward from the solid)
    x = pts
    body_id = np.zeros(len(x), dtype=np.int32)
    from types import SimpleNamespace as NS
    reg = NS(body="part", surface="hole", distance=None, group=None)
    sel, nrm, area = select_mesh_region(reg, x, body_id, ["part"], {0: mesh}, dx)
    c = np.array([0.020, 0.020])
    r = np.hypot(x[sel, 0] - c[0], x[sel, 1] - c[1])
    assert sel.sum() > 50
    assert math.isclose(area, 2 * math.pi * 0.008 * 0.006, rel_tol=0.01)   # the 1.5 mm-sided polygon's wall
    assert r.min() >= 0.008 - 1e-9 and r.max() <= 0.008 + dx
    radial = (x[sel, :2] - c) / r[:, None]
    assert np.all(np.einsum("ij,ij->i", nrm[sel, :2], radial) < -0.9)   # pointing into the hole
    reg_top = NS(body="part", surface="top", distance=None, group=None)
    sel_t, nrm_t, _ = select_mesh_region(reg_top, x, body_id, ["part"], {0: mesh}, dx)
    assert np.allclose(x[sel_t, 2], 0.006) and np.allclose(nrm_t[sel_t], [0, 0, 1])
    # the named surfaces partition the boundary
    total = sum(len(mesh.named_surfaces[g]) for g in ("top", "bottom", "hole", "sides"))
    assert total == len(mesh.named_surfaces["all"])


def test_region_by_physical_volume_group(tmp_path):
    mod = _bracket_module()
    m = mod.part_mesh(0.0, 6.0, 3)
    tets = m.cells_dict["tetra"]
    left = m.points[tets].mean(axis=1)[:, 0] < 30.0
    cells = [("tetra", tets[left]), ("tetra", tets[~left])]
    tags = [np.full(left.sum(), 1), np.full((~left).sum(), 2)]
    mm = meshio.Mesh(m.points, cells, cell_data={"gmsh:physical": tags, "gmsh:geometrical": tags},
                     field_data={"left": np.array([1, 3]), "right": np.array([2, 3])})
    path = tmp_path / "split.msh"
    meshio.write(path, mm, file_format="gmsh22", binary=False)
    doc = {"name": "g", "dimension": 3, "resolution": {"dx": 0.002, "h_over_dx": 1.8},
           "materials": {"al": {"density": 2700.0, "specific_heat": 900.0, "conductivity": 200.0}},
           "bodies": [{"name": "part", "material": "al", "mesh": {"file": str(path), "scale": 1e-3},
                       "initial_temperature": 300.0,
                       "initial_conditions": [{"region": {"body": "part", "group": "right"}, "temperature": 350.0}]}],
           "temperature_boundaries": [{"name": "cold", "region": {"body": "part", "group": "left"},
                                       "temperature": 250.0}],
           "time": {"end": 1.0}}
    ps = build_particles(Scene.model_validate(doc), None)
    xs = ps.x[:, 0]
    # a body of the left group only
    mesh, pts, vol = _fill(path, 3, 0.002, scale=1e-3, volume_groups=["left"])
    assert pts[:, 0].max() <= 0.032 + 1e-9 and abs(vol - mesh.measure) <= mesh.boundary_measure * 0.002
    with pytest.raises(ConfigError, match="not physical volume groups"):
        _fill(path, 3, 0.002, scale=1e-3, volume_groups=["middle"])
    # tetrahedra of the left group reach at most one footprint triangle (2 mm) past x = 30 mm
    assert np.all(xs[ps.fixed] <= 0.032 + 1e-9) and np.all(ps.T_init[ps.fixed] == 250.0)
    assert np.all(xs[~ps.fixed] >= 0.028 - 1e-9)
    assert np.all(ps.T_init[xs > 0.0321] == 350.0)
    assert ps.fixed.sum() > 0.3 * ps.n


def test_planar_mesh_gives_a_2d_body(tmp_path):
    mod = _bracket_module()
    P2, T2 = mod.footprint(60.0, 40.0, (20.0, 20.0), 8.0, 2.0)
    path = tmp_path / "plate2d.vtu"
    meshio.write(path, meshio.Mesh(np.column_stack([P2, np.zeros(len(P2))]), [("triangle", T2)]))
    dx = 1e-3
    mesh, pts, vol = _fill(path, 2, dx, scale=1e-3, rotate_deg=[90.0], translate=[0.1, 0.0])
    assert pts.shape[1] == 2 and mesh.kind == "volume"
    assert abs(vol - mesh.measure) <= mesh.boundary_measure * dx
    # rotated by 90 deg about z, then shifted: x in [0.06, 0.1], y in [0, 0.06]
    assert pts[:, 0].min() >= 0.06 - 1e-9 and pts[:, 0].max() <= 0.1 + 1e-9
    assert pts[:, 1].max() <= 0.06 + 1e-9


def test_open_and_non_manifold_surfaces_are_refused(tmp_path):
    P, T = box_surface([0, 0, 0], [1, 1, 1])
    path = tmp_path / "open.stl"
    meshio.write(path, meshio.Mesh(P, [("triangle", T[:-1])]))
    with pytest.raises(ConfigError, match="open.*one triangle only"):
        load_body_mesh(MeshGeometry(file=path), 3, None, "bodies.0.mesh")
    path = tmp_path / "twoboxes.stl"
    P2b, T2b = box_surface([1, 1, 0], [2, 2, 1])      # touches the first along the edge x=1, y=1
    meshio.write(path, meshio.Mesh(np.concatenate([P, P2b]), [("triangle", np.concatenate([T, T2b + 8]))]))
    with pytest.raises(ConfigError, match="non-manifold"):
        load_body_mesh(MeshGeometry(file=path), 3, None, "bodies.0.mesh")
    flipped = T.copy()
    flipped[0] = flipped[0][::-1]
    path = tmp_path / "flipped.stl"
    meshio.write(path, meshio.Mesh(P, [("triangle", flipped)]))
    with pytest.raises(ConfigError, match="consistently oriented"):
        load_body_mesh(MeshGeometry(file=path), 3, None, "bodies.0.mesh")


def test_unresolved_feature_is_refused(tmp_path):
    P, T = box_surface([0, 0, 0], [0.05, 0.05, 0.0025])   # a 2.5 mm wall: one lattice plane at dx 3 mm
    path = tmp_path / "wall.stl"
    meshio.write(path, meshio.Mesh(P, [("triangle", T)]))
    mesh = load_body_mesh(MeshGeometry(file=path), 3, None, "bodies.0.mesh")
    with pytest.raises(ConfigError, match="one particle thin along z"):
        fill_mesh_body(mesh, 0.003, "s.yaml", "bodies.0.mesh", "wall")
    fill_mesh_body(mesh, 0.001, "s.yaml", "bodies.0.mesh", "wall")     # resolved at 1 mm


def test_bracket_example_vtu_has_body_and_material_ids(tmp_path):
    """configs/sph/bracket_insulated.yaml at a coarse dx for 2 s: the VTU series opens with meshio,
    every particle carries body_id and material_id (two bodies, two materials), the surface heat
    closes the ledger, and the committed meshes are what the script writes."""
    from mdsph.config import load_config
    from sphsolver.simulate import run_scene

    cfg = ROOT / "configs" / "sph" / "bracket_insulated.yaml"
    scene, _ = load_config(cfg, Scene, ["resolution.dx=0.002", "time.end=2.0", "time.outputs=[1.0]",
                                        "checkpoint_interval_s=null"])
    res = run_scene(scene, tmp_path, scene_path=str(cfg), quiet=True)["results"]
    assert res["energy_balance"]["max_relative_residual"] < 1e-12
    vtus = sorted((tmp_path / "vtu").glob("*.vtu"))
    assert len(vtus) == 3
    m = meshio.read(vtus[-1])
    assert m.points.shape == (res["particles"], 3)
    body, mat = m.point_data["body_id"], m.point_data["material_id"]
    assert sorted(np.unique(body).tolist()) == [0, 1] and sorted(np.unique(mat).tolist()) == [0, 1]
    # the layer (body 1) is the polyimide on top: z >= 6 mm; the heated layer is warmer
    z, T = m.points[:, 2], m.point_data["temperature_K"]   # VTU names carry their unit
    assert np.all(z[body == 1] >= 0.006 - 1e-9) and np.all(z[body == 0] < 0.006)
    assert T[body == 1].max() > 295.0 > 293.0 > T[body == 0].max()   # gas heats the layer, the bare plate radiates
    # committed meshes = the script's output
    mod = _bracket_module()
    ref = mod.part_mesh(0.0, 6.0, 3)
    got = meshio.read(ROOT / "configs" / "sph" / "meshes" / "bracket_plate.msh")
    assert np.allclose(got.points, ref.points) and len(got.cells_dict["tetra"]) == len(ref.cells_dict["tetra"])


def test_convection_on_a_curved_mesh_surface_follows_the_lumped_body(tmp_path):
    """A small aluminium cylinder (STL, r 5 mm, 10 mm tall; Bi = h r/k ~ 1e-3) under convection on
    its whole surface: the faces the surface selects carry the mesh's true area (not the
    staircase's), so the mean temperature follows m c dT/dt = h A (T_inf - T) with the particles'
    heat capacity m c and the mesh area A: T = T_inf + (T0 - T_inf) exp(-h A t/(m c))."""
    from sphsolver.boundary_conditions import build_boundary_conditions
    from sphsolver.thermal import build_thermal_operator

    P, T = cylinder_surface(radius=5.0, height=10.0, n=64)
    path = tmp_path / "cyl.stl"
    meshio.write(path, meshio.Mesh(P, [("triangle", T)]))
    h, Tinf, T0 = 500.0, 400.0, 300.0
    doc = {"name": "c", "dimension": 3, "resolution": {"dx": 0.0005, "h_over_dx": 1.8},
           "materials": {"al": {"density": 2700.0, "specific_heat": 900.0, "conductivity": 200.0}},
           "bodies": [{"name": "cyl", "material": "al", "mesh": {"file": str(path), "scale": 1e-3},
                       "initial_temperature": T0}],
           "surface_heat": [{"name": "air", "kind": "convection", "region": {"body": "cyl", "surface": "all"},
                             "heat_transfer_coefficient": h, "ambient_temperature": Tinf}],
           "numerics": {"laplacian": "paper"}, "time": {"end": 1.0}}
    sc = Scene.model_validate(doc)
    ps = build_particles(sc, None)
    op = build_thermal_operator(ps, [], "paper")
    bcs = build_boundary_conditions(sc, ps)
    A = ps.meshes[0].boundary_measure
    assert math.isclose(bcs.area_by_boundary()["air"], A, rel_tol=1e-9)
    mc = float(op.heat_capacity.sum())
    lim = bcs.stability_limit(op.stability_limit()[0], op.heat_capacity)
    t_end = 0.5 * mc / (h * A)                      # half a time constant
    n = int(math.ceil(t_end / (0.5 * lim)))
    Tp = ps.T_init.copy()
    e0 = op.thermal_energy(Tp)
    e_held, e_surf = bcs.explicit_steps(Tp, np.empty_like(Tp), op, t_end / n, n, 0.0)
    Tm = float(np.sum(op.heat_capacity * Tp) / mc)
    ref = Tinf + (T0 - Tinf) * math.exp(-h * A * t_end / mc)
    # lumped-body error: the faces run behind the mean by the internal spread (0.6 K here, Bi 1e-2);
    # measured -0.077 K of a 39 K rise. The staircase's own free-face area (24% short on the
    # curved wall, see boundary_conditions._faces_for) would miss by several K.
    assert abs(Tm - ref) < 0.2, (Tm, ref)
    assert abs(op.thermal_energy(Tp) - e0 - e_held - e_surf) < 1e-12 * abs(e_surf)


def test_mesh_region_errors_name_the_key(tmp_path):
    P, T = box_surface([0, 0, 0], [0.01, 0.01, 0.01])
    path = tmp_path / "cube.stl"
    meshio.write(path, meshio.Mesh(P, [("triangle", T)]))
    doc = {"name": "e", "dimension": 3, "resolution": {"dx": 0.0025, "h_over_dx": 1.8},
           "materials": {"al": {"density": 2700.0, "specific_heat": 900.0, "conductivity": 200.0}},
           "bodies": [{"name": "cube", "material": "al", "mesh": {"file": str(path)}, "initial_temperature": 300.0},
                      {"name": "box", "material": "al", "box": {"lower": [0.02, 0, 0], "upper": [0.03, 0.01, 0.01]},
                       "initial_temperature": 300.0}],
           "temperature_boundaries": [{"name": "t", "region": {"body": "cube", "surface": "top"}, "temperature": 310.0}],
           "time": {"end": 1.0}}
    with pytest.raises(ConfigError, match=r"key 'temperature_boundaries.0.region'.*surface 'top' is not a named "
                                          r"surface of cube.stl \(have: all\)"):
        build_particles(Scene.model_validate(doc), "s.yaml")
    doc["temperature_boundaries"][0]["region"] = {"body": "box", "surface": "all"}
    with pytest.raises(Exception, match="is a box; 'surface' and 'group' select from a mesh body"):
        Scene.model_validate(doc)
    doc["temperature_boundaries"][0]["region"] = {"body": "cube", "surface": "all"}
    ps = build_particles(Scene.model_validate(doc), "s.yaml")
    inside = np.all((ps.x > 1e-9) & (ps.x < 0.01 - 1e-9), axis=1) & (ps.body_id == 0)
    assert ps.fixed[(ps.body_id == 0) & ~inside].all() and not ps.fixed[inside].any() and inside.sum() == 27


def test_2d_planar_mesh_named_lines_carry_surface_heat(tmp_path):
    """A 2D plate with a hole from a planar gmsh mesh whose boundary lines are physical groups
    'hole' and 'outer': region by named line group, outward normals of segments, exposed length =
    the polygon's perimeter, ledger closed (per unit depth)."""
    from sphsolver.boundary_conditions import build_boundary_conditions
    from sphsolver.thermal import build_thermal_operator

    mod = _bracket_module()
    P2, T2 = mod.footprint(60.0, 40.0, (20.0, 20.0), 8.0, 2.0)
    edges = np.concatenate([T2[:, [0, 1]], T2[:, [1, 2]], T2[:, [2, 0]]])
    key = np.sort(edges, axis=1)
    uniq, cnt = np.unique(key, axis=0, return_counts=True)
    bnd = uniq[cnt == 1]
    mid = P2[bnd].mean(axis=1)
    on_hole = np.hypot(mid[:, 0] - 20.0, mid[:, 1] - 20.0) < 8.0 + 1e-6
    pts = np.column_stack([P2, np.zeros(len(P2))])
    cells = [("line", bnd[on_hole]), ("line", bnd[~on_hole]), ("triangle", T2)]
    tags = [np.full(on_hole.sum(), 1), np.full((~on_hole).sum(), 2), np.full(len(T2), 3)]
    path = tmp_path / "plate2d.msh"
    meshio.write(path, meshio.Mesh(pts, cells, cell_data={"gmsh:physical": tags, "gmsh:geometrical": tags},
                                   field_data={"hole": np.array([1, 1]), "outer": np.array([2, 1]),
                                               "plate": np.array([3, 2])}), file_format="gmsh22", binary=False)
    doc = {"name": "p2", "dimension": 2, "resolution": {"dx": 0.001, "h_over_dx": 1.8},
           "materials": {"al": {"density": 2700.0, "specific_heat": 900.0, "conductivity": 200.0}},
           "bodies": [{"name": "plate", "material": "al", "mesh": {"file": str(path), "scale": 1e-3},
                       "initial_temperature": 300.0}],
           "surface_heat": [{"name": "gas", "kind": "convection", "region": {"body": "plate", "surface": "hole"},
                             "heat_transfer_coefficient": 1e3, "ambient_temperature": 600.0}],
           "time": {"end": 1.0}}
    sc = Scene.model_validate(doc)
    ps = build_particles(sc, None)
    mesh = ps.meshes[0]
    hole_len = float(np.linalg.norm(np.diff(mesh.points[mesh.named_surfaces["hole"]], axis=1)[:, 0], axis=1).sum())
    assert math.isclose(hole_len, 2 * math.pi * 0.008, rel_tol=0.01)
    bcs = build_boundary_conditions(sc, ps)
    assert math.isclose(bcs.area_by_boundary()["gas"], hole_len, rel_tol=1e-9)
    heated = np.unique(bcs.face_particle)
    r = np.hypot(ps.x[heated, 0] - 0.02, ps.x[heated, 1] - 0.02)
    assert r.min() >= 0.008 - 1e-9 and r.max() <= 0.008 + 0.001 * math.sqrt(2)
    op = build_thermal_operator(ps, [], "conservative")
    lim = bcs.stability_limit(op.stability_limit()[0], op.heat_capacity)
    T = ps.T_init.copy()
    e0 = op.thermal_energy(T)
    e_held, e_surf = bcs.explicit_steps(T, np.empty_like(T), op, 0.5 * lim, 200, 0.0)
    assert e_surf > 0 and abs(op.thermal_energy(T) - e0 - e_surf) < 1e-12 * e_surf
    assert T[heated].mean() > T.mean() > 300.0
