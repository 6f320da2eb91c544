"""Bodies from mesh files: read (meshio), transform, fill with the lattice, select regions.

- A **volume mesh** (tetrahedra, hexahedra, wedges in 3D; triangles, quads in 2D) is filled by
  a point-in-cell test: every lattice point inside a cell or on its boundary (barycentric
  coordinates >= -1e-9) is a particle.
- A **closed surface** (STL/OBJ/PLY triangles in 3D, closed line loops in 2D) is filled by the
  generalised winding number w(x) = (solid angle of the surface seen from x)/(4 pi) (2D: the
  turning angle / 2 pi): 1 inside, 0 outside, 1/2 on a face, 1/4 on a right-angled edge, 1/8 on
  a box corner; points with |w| >= 0.1 are inside, so lattice points on the surface are kept
  (a box-shaped mesh gives exactly the box lattice). The surface must be closed, manifold and
  consistently oriented (checked; errors name the first bad edge).
- The lattice of a mesh body is x = i dx (origin at 0): bodies whose faces lie on multiples of
  dx meet face to face as boxes do.
- Regions: a named surface (gmsh physical group of boundary triangles/lines, or ``all``)
  selects the body's particles within a distance of it, with the outward normal of the nearest
  facet (used to pick the exposed cell faces and weight their area); a physical volume group
  selects the particles inside its cells.

Units: the mesh file's, times ``scale`` (so 1e-3 for a CAD export in mm); SI after that.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit, prange

from mdsph.errors import ConfigError

VOLUME_CELLS = {3: ("tetra", "hexahedron", "wedge"), 2: ("triangle", "quad")}
FACET_CELLS = {3: ("triangle", "quad"), 2: ("line",)}
#: a lattice point with |winding number| >= this is inside a closed surface
WINDING_INSIDE = 0.1
#: a filled body whose volume misses the mesh's by more than this fraction is refused (dx too coarse)
VOLUME_MISMATCH_LIMIT = 0.25
#: staircase tips (particles one lattice point thin) dropped from a fill: at most this fraction
THIN_DROP_LIMIT = 0.05


@dataclass
class BodyMesh:
    path: Path
    dim: int
    kind: str                       # "volume" or "surface"
    points: np.ndarray              # (P, dim) transformed [m]
    simplices: np.ndarray           # (C, dim+1) volume simplices (volume meshes; empty for surfaces)
    simplex_group: np.ndarray       # (C,) physical tag of each simplex (-1: none)
    facets: np.ndarray              # (F, dim) boundary facets, oriented outward
    named_surfaces: dict = field(default_factory=dict)   # name -> (K, dim) facets (outward)
    volume_groups: dict = field(default_factory=dict)    # name -> physical tag
    measure: float = 0.0            # mesh volume [m^3] (area [m^2] in 2D)
    boundary_measure: float = 0.0   # surface area [m^2] (perimeter [m] in 2D)


def _resolve(path: Path, scene_path, key: str = "") -> Path:
    """The repository's path rule (mdsph.config.resolve_input_path): relative to the scene file."""
    from mdsph.config import resolve_input_path

    return resolve_input_path(path, scene_path, key=key)


def _rotation(angles_deg, dim) -> np.ndarray:
    if angles_deg is None:
        return np.eye(dim)
    if dim == 2:
        a = math.radians(angles_deg[0])
        return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    R = np.eye(3)
    for axis, ang in enumerate(angles_deg):     # x first, then y, then z (extrinsic)
        a = math.radians(ang)
        c, s = math.cos(a), math.sin(a)
        if axis == 0:
            M = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
        elif axis == 1:
            M = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        else:
            M = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        R = M @ R
    return R


def transform_points(pts: np.ndarray, cfg, dim: int) -> np.ndarray:
    scale = np.asarray(cfg.scale if isinstance(cfg.scale, list) else [cfg.scale] * dim, dtype=float)
    out = pts * scale
    out = out @ _rotation(cfg.rotate_deg, dim).T
    if cfg.translate is not None:
        out = out + np.asarray(cfg.translate, dtype=float)
    return out


_TET_SPLIT = {"tetra": [[0, 1, 2, 3]],
              "hexahedron": [[0, 1, 3, 4], [1, 2, 3, 6], [1, 4, 5, 6], [3, 4, 6, 7], [1, 3, 4, 6]],
              "wedge": [[0, 1, 2, 3], [1, 2, 3, 4], [2, 3, 4, 5]],
              "triangle": [[0, 1, 2]], "quad": [[0, 1, 2], [0, 2, 3]], "line": [[0, 1]]}


def _simplex_measure(P, S, dim):
    if dim == 3:
        a, b, c, d = (P[S[:, k]] for k in range(4))
        return np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6.0
    a, b, c = (P[S[:, k]] for k in range(3))
    u, v = b - a, c - a
    return 0.5 * (u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])


def _facet_normals(P, F, dim):
    """Area-weighted normals (right-hand rule in 3D; (dy, -dx) for a segment a -> b in 2D)."""
    if dim == 3:
        a, b, c = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
        return 0.5 * np.cross(b - a, c - a)
    d = P[F[:, 1]] - P[F[:, 0]]
    return np.stack([d[:, 1], -d[:, 0]], axis=1)


def _boundary_of_simplices(S, dim):
    """Facets used by one simplex only, oriented outward (as an (F, dim) array)."""
    if dim == 3:
        local = [(1, 2, 3, 0), (0, 3, 2, 1), (0, 1, 3, 2), (0, 2, 1, 3)]
    else:
        local = [(1, 2, 0), (2, 0, 1), (0, 1, 2)]
    faces, opp = [], []
    for loc in local:
        faces.append(S[:, loc[:dim]])
        opp.append(S[:, loc[dim]])
    faces = np.concatenate(faces)
    opp = np.concatenate(opp)
    key = np.sort(faces, axis=1)
    _, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    once = counts[inv.ravel()] == 1
    return faces[once], opp[once]


def _orient_outward(P, F, opp, dim):
    n = _facet_normals(P, F, dim)
    to_opp = P[opp] - P[F[:, 0]]
    flip = np.einsum("ij,ij->i", n, to_opp) > 0
    F = F.copy()
    F[flip, 0], F[flip, 1] = F[flip, 1].copy(), F[flip, 0].copy()
    return F


def _check_closed(P, F, dim, where, key, path):
    """Closed, manifold, consistently oriented surface (3D) or closed loops (2D)."""
    if dim == 2:
        deg = np.bincount(F.ravel(), minlength=P.shape[0])
        used = deg > 0
        bad = np.flatnonzero(used & (deg != 2))
        if bad.size:
            raise ConfigError(f"{where}: key '{key}': {path}: the outline is not closed: {bad.size} vertices belong "
                              f"to {sorted(set(deg[bad].tolist()))} segments instead of 2 (first at "
                              f"{P[bad[0]].round(9).tolist()}); a 2D surface mesh must be closed line loops")
        outdeg = np.bincount(F[:, 0], minlength=P.shape[0])
        if np.any(outdeg[used] != 1):
            raise ConfigError(f"{where}: key '{key}': {path}: the outline's segments are not consistently oriented")
        return
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    und = np.sort(e, axis=1)
    uniq, inv, counts = np.unique(und, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    openE = np.flatnonzero(counts == 1)
    if openE.size:
        a, b = uniq[openE[0]]
        raise ConfigError(f"{where}: key '{key}': {path}: the surface is open: {openE.size} edges belong to one "
                          f"triangle only (first from {P[a].round(9).tolist()} to {P[b].round(9).tolist()}); a "
                          f"surface mesh must be closed (watertight) to define a solid; close it in the CAD/mesh "
                          f"tool or export a volume mesh")
    nonman = np.flatnonzero(counts > 2)
    if nonman.size:
        a, b = uniq[nonman[0]]
        raise ConfigError(f"{where}: key '{key}': {path}: the surface is non-manifold: {nonman.size} edges are "
                          f"shared by more than two triangles (first from {P[a].round(9).tolist()} to "
                          f"{P[b].round(9).tolist()}); split touching solids into separate bodies")
    # consistently oriented: the two triangles of an edge traverse it in opposite directions
    forward = e[:, 0] < e[:, 1]
    fsum = np.bincount(inv, weights=forward.astype(float), minlength=uniq.shape[0])
    badO = np.flatnonzero(fsum != 1)
    if badO.size:
        a, b = uniq[badO[0]]
        raise ConfigError(f"{where}: key '{key}': {path}: the triangles are not consistently oriented ({badO.size} "
                          f"edges traversed twice in the same direction, first from {P[a].round(9).tolist()} to "
                          f"{P[b].round(9).tolist()}); fix the normals in the mesh tool")


def _merge_points(P, cells):
    span = float(np.ptp(P, axis=0).max()) if P.size else 1.0
    q = np.round(P / (span * 1e-9 if span > 0 else 1.0)).astype(np.int64)
    _, first, inv = np.unique(q, axis=0, return_index=True, return_inverse=True)
    inv = inv.ravel()
    return P[first], [(t, inv[c]) for t, c in cells]


def load_body_mesh(cfg, dim: int, scene_path, key: str) -> BodyMesh:
    """Read and transform a body's mesh; volume or closed surface (checked)."""
    import meshio

    where = str(scene_path) if scene_path is not None else "<scene>"
    path = _resolve(cfg.file, scene_path, f"{key}.file")
    if not path.exists():
        raise ConfigError(f"{where}: key '{key}.file': {cfg.file} does not exist (a relative path is taken from the "
                          f"scene file's folder)")
    try:
        m = meshio.read(path)
    except Exception as exc:  # meshio raises many types for unreadable files
        raise ConfigError(f"{where}: key '{key}.file': {path}: meshio cannot read it ({exc})") from None
    pts = np.asarray(m.points, dtype=float)
    if dim == 2:
        if pts.shape[1] == 3:
            if np.ptp(pts[:, 2]) > 1e-9 * max(float(np.ptp(pts[:, :2])), 1e-300):
                raise ConfigError(f"{where}: key '{key}.file': {path}: a 2D scene needs a planar mesh in the x-y "
                                  f"plane (z spans {np.ptp(pts[:, 2]):g})")
            pts = pts[:, :2]
    elif pts.shape[1] != 3:
        raise ConfigError(f"{where}: key '{key}.file': {path}: a 3D scene needs 3D points")
    phys = m.cell_data.get("gmsh:physical")
    cells = []
    tags = []
    for bi, blk in enumerate(m.cells):
        cells.append((blk.type, np.asarray(blk.data, dtype=np.int64)))
        tags.append(np.asarray(phys[bi], dtype=np.int64) if phys is not None else np.full(len(blk.data), -1))
    pts, cells = _merge_points(pts, cells)
    pts = transform_points(pts, cfg, dim)
    names = {}     # (tag, entity dim) -> name
    for nm, val in (m.field_data or {}).items():
        arr = np.atleast_1d(val)
        if arr.size >= 2:
            names[(int(arr[0]), int(arr[1]))] = nm
    vol_S, vol_G, fac_S, fac_G = [], [], [], []
    for (ctype, conn), tg in zip(cells, tags):
        if ctype in VOLUME_CELLS[dim]:
            for loc in _TET_SPLIT[ctype]:
                vol_S.append(conn[:, loc])
                vol_G.append(tg)
        elif ctype in FACET_CELLS[dim]:
            for loc in _TET_SPLIT[ctype]:
                fac_S.append(conn[:, loc])
                fac_G.append(tg)
    vgroups = {nm: t for (t, d), nm in names.items() if d == dim}
    if vol_S:
        S = np.concatenate(vol_S)
        G = np.concatenate(vol_G)
        if cfg.volume_groups:
            missing = [g for g in cfg.volume_groups if g not in vgroups]
            if missing:
                raise ConfigError(f"{where}: key '{key}.volume_groups': {', '.join(missing)} not physical volume "
                                  f"groups of {path.name} (have: {', '.join(sorted(vgroups)) or 'none'})")
            keep = np.isin(G, [vgroups[g] for g in cfg.volume_groups])
            S, G = S[keep], G[keep]
        meas = _simplex_measure(pts, S, dim)
        neg = meas < 0
        S[neg, 0], S[neg, 1] = S[neg, 1].copy(), S[neg, 0].copy()
        F, opp = _boundary_of_simplices(S, dim)
        F = _orient_outward(pts, F, opp, dim)
        kind = "volume"
        measure = float(np.abs(meas).sum())
    else:
        if not fac_S:
            raise ConfigError(f"{where}: key '{key}.file': {path}: no {'/'.join(VOLUME_CELLS[dim])} volume cells and "
                              f"no {'/'.join(FACET_CELLS[dim])} surface cells to build a {dim}D body from")
        S = np.zeros((0, dim + 1), np.int64)
        G = np.zeros(0, np.int64)
        F = np.concatenate(fac_S)
        _check_closed(pts, F, dim, where, f"{key}.file", path)
        # divergence theorem: V = 1/dim sum x_c . n_f A_f; flip everything if inward
        n = _facet_normals(pts, F, dim)
        cen = pts[F].mean(axis=1)
        measure = float(np.einsum("ij,ij->i", cen, n).sum() / dim)
        if measure < 0:
            F = F[:, ::-1].copy()
            measure = -measure
        kind = "surface"
        if cfg.volume_groups:
            raise ConfigError(f"{where}: key '{key}.volume_groups': {path.name} is a surface mesh (no volume cells)")
    bnd = float(np.linalg.norm(_facet_normals(pts, F, dim), axis=1).sum())
    named = {"all": F}
    if fac_S:
        FS = np.concatenate(fac_S)
        FG = np.concatenate(fac_G)
        # orient each named facet like the boundary facet it matches (files store either way)
        bkey = {tuple(sorted(f)): f for f in F.tolist()}
        for (t, d), nm in names.items():
            if d != dim - 1:
                continue
            sel = FS[FG == t]
            oriented = [bkey.get(tuple(sorted(f))) for f in sel.tolist()]
            good = [f for f in oriented if f is not None]
            if len(good) < len(oriented) and not cfg.volume_groups:
                raise ConfigError(f"{where}: key '{key}.file': {path}: physical surface '{nm}' has "
                                  f"{len(oriented) - len(good)} facets that are not on the body's boundary")
            named[nm] = np.asarray(good, dtype=np.int64).reshape(-1, dim)
    return BodyMesh(path, dim, kind, pts, S, G, F, named, vgroups, measure, bnd)


# ---------------------------------------------------------------------------------- numba kernels
@njit(cache=True, parallel=True, fastmath=True)
def winding_numbers_3d(q, P, F):
    """Generalised winding number of the closed triangle surface (P, F) at points q (Van
    Oosterom-Strackee solid angles / 4 pi)."""
    nq = q.shape[0]
    w = np.zeros(nq)
    for i in prange(nq):
        s = 0.0
        for f in range(F.shape[0]):
            ax = P[F[f, 0], 0] - q[i, 0]
            ay = P[F[f, 0], 1] - q[i, 1]
            az = P[F[f, 0], 2] - q[i, 2]
            bx = P[F[f, 1], 0] - q[i, 0]
            by = P[F[f, 1], 1] - q[i, 1]
            bz = P[F[f, 1], 2] - q[i, 2]
            cx = P[F[f, 2], 0] - q[i, 0]
            cy = P[F[f, 2], 1] - q[i, 1]
            cz = P[F[f, 2], 2] - q[i, 2]
            la = math.sqrt(ax * ax + ay * ay + az * az)
            lb = math.sqrt(bx * bx + by * by + bz * bz)
            lc = math.sqrt(cx * cx + cy * cy + cz * cz)
            det = ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx)
            den = la * lb * lc + (ax * bx + ay * by + az * bz) * lc + (bx * cx + by * cy + bz * cz) * la \
                + (cx * ax + cy * ay + cz * az) * lb
            # a point in the triangle's plane (on the surface, or on a face's extension): its
            # contribution is 0 off the triangle and +-2 pi (sign of a rounded zero) on it; taking
            # 0 gives the on-surface value (1/2 on a face, 1/4 on a right-angled edge, ...)
            if abs(det) <= 1e-12 * la * lb * lc:
                continue
            s += 2.0 * math.atan2(det, den)
        w[i] = s / (4.0 * math.pi)
    return w


@njit(cache=True, parallel=True, fastmath=True)
def winding_numbers_2d(q, P, F):
    """Winding number of closed segment loops (P, F) at points q (sum of turning angles / 2 pi)."""
    nq = q.shape[0]
    w = np.zeros(nq)
    for i in prange(nq):
        s = 0.0
        for f in range(F.shape[0]):
            ax = P[F[f, 0], 0] - q[i, 0]
            ay = P[F[f, 0], 1] - q[i, 1]
            bx = P[F[f, 1], 0] - q[i, 0]
            by = P[F[f, 1], 1] - q[i, 1]
            cr = ax * by - ay * bx
            if abs(cr) <= 1e-12 * math.sqrt((ax * ax + ay * ay) * (bx * bx + by * by)):
                continue      # on the segment's line: 0 off it, +-pi on it (take 0: on-boundary value)
            s += math.atan2(cr, ax * bx + ay * by)
        w[i] = s / (2.0 * math.pi)
    return w


@njit(cache=True, fastmath=True)
def lattice_in_simplices(P, S, dx, lo_idx, shape, tol):
    """Mark the lattice points i dx (i - lo_idx in [0, shape)) inside or on any simplex (P, S):
    barycentric coordinates >= -tol. Returns a flat bool grid (C order)."""
    dim = P.shape[1]
    total = 1
    for d in range(dim):
        total *= shape[d]
    grid = np.zeros(total, dtype=np.bool_)
    M = np.zeros((dim, dim))
    Minv = np.zeros((dim, dim))
    for c in range(S.shape[0]):
        for a in range(dim):
            for b in range(dim):
                M[a, b] = P[S[c, b + 1], a] - P[S[c, 0], a]
        if dim == 3:
            det = (M[0, 0] * (M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1]) - M[0, 1] * (M[1, 0] * M[2, 2] - M[1, 2] * M[2, 0])
                   + M[0, 2] * (M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]))
            if det == 0.0:
                continue
            Minv[0, 0] = (M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1]) / det
            Minv[0, 1] = (M[0, 2] * M[2, 1] - M[0, 1] * M[2, 2]) / det
            Minv[0, 2] = (M[0, 1] * M[1, 2] - M[0, 2] * M[1, 1]) / det
            Minv[1, 0] = (M[1, 2] * M[2, 0] - M[1, 0] * M[2, 2]) / det
            Minv[1, 1] = (M[0, 0] * M[2, 2] - M[0, 2] * M[2, 0]) / det
            Minv[1, 2] = (M[0, 2] * M[1, 0] - M[0, 0] * M[1, 2]) / det
            Minv[2, 0] = (M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]) / det
            Minv[2, 1] = (M[0, 1] * M[2, 0] - M[0, 0] * M[2, 1]) / det
            Minv[2, 2] = (M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]) / det
        else:
            det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
            if det == 0.0:
                continue
            Minv[0, 0] = M[1, 1] / det
            Minv[0, 1] = -M[0, 1] / det
            Minv[1, 0] = -M[1, 0] / det
            Minv[1, 1] = M[0, 0] / det
        lo = np.empty(dim, dtype=np.int64)
        hi = np.empty(dim, dtype=np.int64)
        for a in range(dim):
            mn = P[S[c, 0], a]
            mx = mn
            for k in range(1, dim + 1):
                v = P[S[c, k], a]
                mn = min(mn, v)
                mx = max(mx, v)
            lo[a] = max(int(math.ceil(mn / dx - 1e-7)) - lo_idx[a], 0)
            hi[a] = min(int(math.floor(mx / dx + 1e-7)) - lo_idx[a], shape[a] - 1)
        ny = hi[1] - lo[1] + 1
        nz = (hi[2] - lo[2] + 1) if dim == 3 else 1
        nx = hi[0] - lo[0] + 1
        if nx <= 0 or ny <= 0 or nz <= 0:
            continue
        for ix in range(lo[0], hi[0] + 1):
            for iy in range(lo[1], hi[1] + 1):
                for iz in range(nz):
                    kz = (lo[2] + iz) if dim == 3 else 0
                    r0 = (ix + lo_idx[0]) * dx - P[S[c, 0], 0]
                    r1 = (iy + lo_idx[1]) * dx - P[S[c, 0], 1]
                    r2 = ((kz + lo_idx[2]) * dx - P[S[c, 0], 2]) if dim == 3 else 0.0
                    inside = True
                    ssum = 0.0
                    for a in range(dim):
                        lam = Minv[a, 0] * r0 + Minv[a, 1] * r1
                        if dim == 3:
                            lam += Minv[a, 2] * r2
                        ssum += lam
                        if lam < -tol:
                            inside = False
                    if inside and ssum <= 1.0 + tol:
                        if dim == 3:
                            grid[(ix * shape[1] + iy) * shape[2] + kz] = True
                        else:
                            grid[ix * shape[1] + iy] = True
    return grid


@njit(cache=True, fastmath=True)
def _dist2_triangle(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Squared distance from p to triangle abc (closest point by Voronoi regions; Ericson,
    Real-Time Collision Detection, 5.1.5)."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        qx, qy, qz = ax, ay, az
    else:
        bpx, bpy, bpz = px - bx, py - by, pz - bz
        d3 = abx * bpx + aby * bpy + abz * bpz
        d4 = acx * bpx + acy * bpy + acz * bpz
        cpx, cpy, cpz = px - cx, py - cy, pz - cz
        d5 = abx * cpx + aby * cpy + abz * cpz
        d6 = acx * cpx + acy * cpy + acz * cpz
        vc = d1 * d4 - d3 * d2
        vb = d5 * d2 - d1 * d6
        va = d3 * d6 - d5 * d4
        if d3 >= 0.0 and d4 <= d3:
            qx, qy, qz = bx, by, bz
        elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
            v = d1 / (d1 - d3)
            qx, qy, qz = ax + v * abx, ay + v * aby, az + v * abz
        elif d6 >= 0.0 and d5 <= d6:
            qx, qy, qz = cx, cy, cz
        elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
            w = d2 / (d2 - d6)
            qx, qy, qz = ax + w * acx, ay + w * acy, az + w * acz
        elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
            w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
            qx, qy, qz = bx + w * (cx - bx), by + w * (cy - by), bz + w * (cz - bz)
        else:
            den = 1.0 / (va + vb + vc)
            v = vb * den
            w = vc * den
            qx, qy, qz = ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w
    return (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2


@njit(cache=True, parallel=True, fastmath=True)
def nearest_facet(q, P, F):
    """(distance [m], index of the nearest facet) of each point q to the facets F (triangles in
    3D, segments in 2D)."""
    nq = q.shape[0]
    dim = q.shape[1]
    dist = np.full(nq, np.inf)
    idx = np.full(nq, -1, dtype=np.int64)
    for i in prange(nq):
        best = np.inf
        bi = -1
        for f in range(F.shape[0]):
            if dim == 3:
                a = F[f, 0]
                b = F[f, 1]
                c = F[f, 2]
                r = _dist2_triangle(q[i, 0], q[i, 1], q[i, 2], P[a, 0], P[a, 1], P[a, 2],
                                    P[b, 0], P[b, 1], P[b, 2], P[c, 0], P[c, 1], P[c, 2])
            else:
                a = F[f, 0]
                b = F[f, 1]
                dxs = P[b, 0] - P[a, 0]
                dys = P[b, 1] - P[a, 1]
                L2 = dxs * dxs + dys * dys
                s = 0.0
                if L2 > 0.0:
                    s = min(max(((q[i, 0] - P[a, 0]) * dxs + (q[i, 1] - P[a, 1]) * dys) / L2, 0.0), 1.0)
                r = (q[i, 0] - P[a, 0] - s * dxs) ** 2 + (q[i, 1] - P[a, 1] - s * dys) ** 2
            if r < best:
                best = r
                bi = f
        dist[i] = math.sqrt(best)
        idx[i] = bi
    return dist, idx


# ---------------------------------------------------------------------------------- fill and select
def _lattice_box(points, dx):
    lo_idx = np.floor(points.min(axis=0) / dx - 1e-7).astype(np.int64)
    hi_idx = np.ceil(points.max(axis=0) / dx + 1e-7).astype(np.int64)
    shape = (hi_idx - lo_idx + 1).astype(np.int64)
    return lo_idx, shape


def _grid_points(lo_idx, shape, dx):
    axes = [(lo_idx[d] + np.arange(shape[d])) * dx for d in range(len(shape))]
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([a.ravel() for a in g], axis=1)


def lattice_inside(mesh: BodyMesh, dx: float, simplices=None) -> np.ndarray:
    """Lattice points i dx inside the mesh (or inside ``simplices`` of a volume mesh)."""
    lo_idx, shape = _lattice_box(mesh.points, dx)
    if mesh.kind == "volume":
        S = mesh.simplices if simplices is None else simplices
        grid = lattice_in_simplices(np.ascontiguousarray(mesh.points), np.ascontiguousarray(S), float(dx),
                                    lo_idx, shape, 1e-9)
        return _grid_points(lo_idx, shape, dx)[grid]
    q = _grid_points(lo_idx, shape, dx)
    P = np.ascontiguousarray(mesh.points)
    F = np.ascontiguousarray(mesh.facets)
    w = winding_numbers_3d(q, P, F) if mesh.dim == 3 else winding_numbers_2d(q, P, F)
    return q[np.abs(w) >= WINDING_INSIDE]


def _drop_thin(pts, dx, where, key, body_name, mesh):
    """Drop particles that own a cell of zero width (see fill_mesh_body); (pts, cell extents)."""
    from .cells import cell_extents

    # a lattice point whose neighbours on both sides of an axis are outside owns a cell of zero
    # width (no heat capacity): the staircase tips of curved faces at their extremes, or a wall
    # thinner than the lattice. Tips are dropped (repeatedly: dropping can expose new ones); if
    # that removes more than THIN_DROP_LIMIT of the body, a feature is unresolved.
    n0 = pts.shape[0]
    dropped, first = 0, None
    while True:
        ext = cell_extents(pts, np.full(pts.shape[0], dx))
        thin = np.all(ext == 0.0, axis=2)
        bad = thin.any(axis=1)
        if not bad.any():
            break
        if first is None:
            i, d = np.argwhere(thin)[0]
            first = (pts[i].round(9).tolist(), "xyz"[d])
        dropped += int(bad.sum())
        pts = pts[~bad]
        if dropped > THIN_DROP_LIMIT * n0 or pts.shape[0] == 0:
            raise ConfigError(f"{where}: key '{key}': body '{body_name}': at dx = {dx:g} m a feature of mesh "
                              f"{mesh.path.name} is one particle thin along {first[1]} ({dropped} of {n0} particles "
                              f"own no volume, first at {first[0]} m): a wall, rib or tip needs at least two particles "
                              f"across; use dx <= half the thinnest feature")
    return pts, ext


def fill_mesh_body(mesh: BodyMesh, dx: float, where: str, key: str, body_name: str,
                   exclude_upper=None) -> np.ndarray:
    """The body's particles; refuses a dx that leaves the mesh's features unresolved."""
    from .cells import cell_volumes

    pts = lattice_inside(mesh, dx)
    if pts.shape[0] == 0:
        raise ConfigError(f"{where}: key '{key}': body '{body_name}' holds no lattice point at dx = {dx:g} m (mesh "
                          f"{mesh.path.name}, extent {np.ptp(mesh.points, axis=0).round(9).tolist()} m); check "
                          f"mesh.scale (e.g. 1e-3 for a mesh in mm) or use a smaller dx")
    pts, ext = _drop_thin(pts, dx, where, key, body_name, mesh)
    vol = float(cell_volumes(ext).sum())
    if abs(vol - mesh.measure) > VOLUME_MISMATCH_LIMIT * mesh.measure:
        raise ConfigError(f"{where}: key '{key}': body '{body_name}': at dx = {dx:g} m the particles fill "
                          f"{vol:.6g} of the mesh's {mesh.measure:.6g} {'m^3' if mesh.dim == 3 else 'm^2'} "
                          f"({100 * (vol / mesh.measure - 1):+.1f}%): dx is too coarse for the mesh's features")
    if exclude_upper is not None:
        hi = mesh.points.max(axis=0)
        for d, ex in enumerate(exclude_upper):
            if ex:
                pts = pts[pts[:, d] < hi[d] - 1e-6 * dx]
    if pts.shape[0] == 0:
        raise ConfigError(f"{where}: key '{key}': body '{body_name}' holds no lattice point at dx = {dx:g} m (mesh "
                          f"{mesh.path.name}, extent {np.ptp(mesh.points, axis=0).round(9).tolist()} m); check "
                          f"mesh.scale (e.g. 1e-3 for a mesh in mm) or use a smaller dx")
    if exclude_upper is not None and any(exclude_upper):
        pts, _ = _drop_thin(pts, dx, where, key, body_name, mesh)
    return pts


def select_mesh_region(region, x, body_id, body_names, meshes: dict, dx):
    """(mask, normals, area): particles of ``region.body`` near a named surface (normals: (N, dim)
    unit outward normal of the nearest facet, zero elsewhere; area: the surface's true area
    [m^(dim-1)]) or inside a volume group (normals and area None)."""
    b = body_names.index(region.body)
    mesh = meshes.get(b)
    if mesh is None:
        raise ConfigError(f"region: body '{region.body}' is not a mesh body; 'surface' and 'group' select "
                          f"from a body's mesh (use 'box' or 'side' for box bodies)")
    dx = np.asarray(dx, dtype=float)
    inb = body_id == b
    dxb = float(dx[inb].min()) if dx.ndim else float(dx)
    n, dim = x.shape
    if region.group is not None:
        if region.group not in mesh.volume_groups:
            raise ConfigError(f"region: group '{region.group}' is not a physical volume group of {mesh.path.name} "
                              f"(have: {', '.join(sorted(mesh.volume_groups)) or 'none'})")
        S = mesh.simplices[mesh.simplex_group == mesh.volume_groups[region.group]]
        inside = lattice_inside(mesh, dxb, S)
        keys = {tuple(k) for k in np.rint(inside / dxb).astype(np.int64).tolist()}
        xi = np.rint(x / dxb).astype(np.int64)
        on_lattice = np.all(np.abs(x / dxb - xi) < 1e-6, axis=1)
        mask = np.array([bool(inb[i] and on_lattice[i] and tuple(xi[i]) in keys) for i in range(n)], dtype=bool)
        return mask, None, None
    if region.surface not in mesh.named_surfaces:
        raise ConfigError(f"region: surface '{region.surface}' is not a named surface of {mesh.path.name} "
                          f"(have: {', '.join(sorted(mesh.named_surfaces))})")
    F = mesh.named_surfaces[region.surface]
    dist_max = region.distance if region.distance is not None else 0.99 * dxb
    P = mesh.points
    lo = P[np.unique(F)].min(axis=0) - dist_max
    hi = P[np.unique(F)].max(axis=0) + dist_max
    cand = np.flatnonzero(inb & np.all((x >= lo) & (x <= hi), axis=1))
    mask = np.zeros(n, dtype=bool)
    normals = np.zeros((n, dim))
    if cand.size and F.shape[0]:
        d, f = nearest_facet(np.ascontiguousarray(x[cand]), np.ascontiguousarray(P), np.ascontiguousarray(F))
        ok = d <= dist_max * (1 + 1e-9)
        nrm = _facet_normals(P, F[f[ok]], dim)
        nrm /= np.linalg.norm(nrm, axis=1)[:, None]
        mask[cand[ok]] = True
        normals[cand[ok]] = nrm
    area = float(np.linalg.norm(_facet_normals(P, F, dim), axis=1).sum())
    return mask, normals, area


def mesh_bounds(cfg, dim: int, scene_path) -> tuple[np.ndarray, np.ndarray] | None:
    """Transformed bounding box of a body's mesh (cost estimate), or None when unreadable."""
    try:
        import meshio

        m = meshio.read(_resolve(cfg.file, scene_path))
        pts = np.asarray(m.points, dtype=float)[:, :dim]
        pts = transform_points(pts, cfg, dim)
        return pts.min(axis=0), pts.max(axis=0)
    except Exception:
        return None
