#!/usr/bin/env python
"""Write the example part of configs/sph/bracket_insulated.yaml: an aluminium bracket plate with
a bolt hole, and the polyimide layer bonded on its top face, as gmsh 2.2 volume meshes (.msh)
with named surfaces, using only meshio, numpy and scipy (no CAD kernel needed).

    python scripts/make_bracket_mesh.py [--out configs/sph/meshes]

Geometry (mm; the scene scales by 1e-3): plate 60 x 40 x 6 with a hole of diameter 16 centred
at (20, 20); layer 60 x 40 x 2 on top (z 6..8) with the same hole. Physical groups:
surfaces ``top``, ``bottom``, ``hole``, ``sides``; volume ``solid``.

The footprint is a Delaunay triangulation (boundary, hole and interior points; triangles
whose centroid lies in the hole dropped), extruded in layers; each prism is split into three
tetrahedra by the sorted-vertex rule, so neighbouring prisms split their shared faces the
same way (a conforming mesh: interior faces are shared by exactly two tetrahedra).
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import meshio
import numpy as np
from scipy.spatial import Delaunay

PLATE = {"width": 60.0, "depth": 40.0, "hole_centre": (20.0, 20.0), "hole_radius": 8.0}
GROUP_TAGS = {"top": 1, "bottom": 2, "hole": 3, "sides": 4, "solid": 10}


def footprint(width, depth, centre, radius, spacing):
    """2D triangles of the rectangle minus the hole: (points (P, 2), triangles (T, 3))."""
    pts = []
    nx, ny = int(round(width / spacing)), int(round(depth / spacing))
    for i in range(nx + 1):
        pts += [(i * width / nx, 0.0), (i * width / nx, depth)]
    for j in range(1, ny):
        pts += [(0.0, j * depth / ny), (width, j * depth / ny)]
    nc = max(12, int(math.ceil(2 * math.pi * radius / (0.5 * spacing))))
    for k in range(nc):
        a = 2 * math.pi * k / nc
        pts.append((centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a)))
    for i in range(1, nx):
        for j in range(1, ny):
            x, y = i * width / nx, j * depth / ny
            if math.hypot(x - centre[0], y - centre[1]) > radius + 0.5 * spacing:
                pts.append((x, y))
    P = np.array(pts)
    T = Delaunay(P).simplices
    cen = P[T].mean(axis=1)
    keep = np.hypot(cen[:, 0] - centre[0], cen[:, 1] - centre[1]) > radius
    return P, T[keep]


def extrude(P2, T2, z0, z1, layers):
    """Tetrahedra of the footprint extruded from z0 to z1."""
    n2 = P2.shape[0]
    zs = np.linspace(z0, z1, layers + 1)
    P = np.concatenate([np.column_stack([P2, np.full(n2, z)]) for z in zs])
    tets = []
    T = np.sort(T2, axis=1)                 # sorted-vertex rule: conforming splits
    for k in range(layers):
        lo, hi = k * n2, (k + 1) * n2
        a, b, c = T[:, 0] + lo, T[:, 1] + lo, T[:, 2] + lo
        A, B, C = T[:, 0] + hi, T[:, 1] + hi, T[:, 2] + hi
        tets += [np.stack([a, b, c, A], 1), np.stack([b, c, A, B], 1), np.stack([c, A, B, C], 1)]
    return P, np.concatenate(tets)


def boundary_triangles(P, tets):
    faces = np.concatenate([tets[:, [1, 2, 3]], tets[:, [0, 2, 3]], tets[:, [0, 1, 3]], tets[:, [0, 1, 2]]])
    key = np.sort(faces, axis=1)
    uniq, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    if cnt.max() > 2:
        raise RuntimeError("non-conforming extrusion: a face is shared by more than two tetrahedra")
    return uniq[cnt == 1]


def classify(P, F, z0, z1, centre, radius):
    cen = P[F].mean(axis=1)
    tol = 1e-6 * max(1.0, z1)
    groups = {}
    top = np.abs(cen[:, 2] - z1) < tol
    bottom = np.abs(cen[:, 2] - z0) < tol
    r = np.hypot(cen[:, 0] - centre[0], cen[:, 1] - centre[1])
    hole = ~top & ~bottom & (r < radius + 1e-6)
    sides = ~top & ~bottom & ~hole
    for name, sel in (("top", top), ("bottom", bottom), ("hole", hole), ("sides", sides)):
        groups[name] = F[sel]
    return groups


def part_mesh(z0, z1, layers, spacing=2.0, plate=PLATE) -> meshio.Mesh:
    P2, T2 = footprint(plate["width"], plate["depth"], plate["hole_centre"], plate["hole_radius"], spacing)
    P, tets = extrude(P2, T2, z0, z1, layers)
    # positive orientation (meshio/gmsh convention)
    a, b, c, d = (P[tets[:, k]] for k in range(4))
    neg = np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) < 0
    tets[neg, 0], tets[neg, 1] = tets[neg, 1].copy(), tets[neg, 0].copy()
    groups = classify(P, boundary_triangles(P, tets), z0, z1, plate["hole_centre"], plate["hole_radius"])
    cells = [("triangle", groups[g]) for g in ("top", "bottom", "hole", "sides")] + [("tetra", tets)]
    tags = [np.full(len(groups[g]), GROUP_TAGS[g]) for g in ("top", "bottom", "hole", "sides")] + \
           [np.full(len(tets), GROUP_TAGS["solid"])]
    field_data = {g: np.array([t, 2 if g != "solid" else 3]) for g, t in GROUP_TAGS.items()}
    return meshio.Mesh(P, cells, cell_data={"gmsh:physical": tags, "gmsh:geometrical": tags}, field_data=field_data)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "configs" / "sph" / "meshes")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, (z0, z1, layers) in {"bracket_plate.msh": (0.0, 6.0, 3), "bracket_layer.msh": (6.0, 8.0, 1)}.items():
        m = part_mesh(z0, z1, layers)
        path = args.out / name
        meshio.write(path, m, file_format="gmsh22", binary=False)
        print(f"wrote {path}: {len(m.points)} points, {sum(len(c.data) for c in m.cells if c.type == 'tetra')} tetrahedra")


if __name__ == "__main__":
    main()
