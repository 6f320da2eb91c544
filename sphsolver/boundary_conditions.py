"""Boundary conditions from the scene config to arrays: surface heat (flux, convection,
radiation) on the free cell faces of a region's particles, time tables of held temperatures,
and the thermal drivers' hooks that step them (docs/thermal-solver.md, "Boundary conditions").

The physics lives in :mod:`sphsolver.kernels.boundary_flux`; this module selects the faces,
packs the (t, value) tables and keeps the energy ledger's surface term.

Units: SI (m, s, K, W); areas per unit depth in 2D, per unit cross-section in 1D.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from mdsph.errors import ConfigError

from .kernels.boundary_flux import (KIND_CONVECTION, KIND_HEAT_FLUX, KIND_RADIATION, STEFAN_BOLTZMANN,
                                    apply_held_temperatures, explicit_heat_steps_surface, surface_heat_linearised,
                                    surface_heat_power)
from .thermal import theta_steps
from .time_tables import series_table

KINDS = {"heat_flux": KIND_HEAT_FLUX, "convection": KIND_CONVECTION, "radiation": KIND_RADIATION}
SIDES = {"xmin": (0, 0), "xmax": (0, 1), "ymin": (1, 0), "ymax": (1, 1), "zmin": (2, 0), "zmax": (2, 1)}


def _pack(tables: list[tuple[np.ndarray, np.ndarray]], channels: int):
    """tables: per item a list of `channels` (t, v) pairs -> padded (n, channels, M) arrays + counts."""
    n = len(tables)
    width = max([len(t) for item in tables for t, _ in item] + [1])
    tt = np.zeros((n, channels, width))
    vv = np.zeros((n, channels, width))
    nn = np.ones((n, channels), dtype=np.int64)
    for i, item in enumerate(tables):
        for c, (t, v) in enumerate(item):
            tt[i, c, :len(t)] = t
            vv[i, c, :len(v)] = v
            nn[i, c] = len(t)
    return tt, vv, nn


def free_faces(ext: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every free cell face: (particle, axis, side 0/1, area [m^(dim-1)]). A face on side s of
    axis d is free where the cell stops at the particle (ext[i, d, s] == 0); its area is the
    cell's cross-section prod_{a != d} (lower_a + upper_a) (1 in 1D)."""
    n, dim, _ = ext.shape
    width = ext.sum(axis=2)
    P, D, S, A = [], [], [], []
    for d in range(dim):
        others = [a for a in range(dim) if a != d]
        area = np.prod(width[:, others], axis=1) if others else np.ones(n)
        for s in (0, 1):
            idx = np.flatnonzero(ext[:, d, s] == 0.0)
            P.append(idx)
            D.append(np.full(idx.size, d))
            S.append(np.full(idx.size, s))
            A.append(area[idx])
    return (np.concatenate(P).astype(np.int64), np.concatenate(D).astype(np.int64),
            np.concatenate(S).astype(np.int64), np.concatenate(A))


@dataclass
class ThermalBoundaryConditions:
    """Packed surface heat and held-temperature tables of a scene (static particles)."""

    names: list[str]
    kinds: list[str]
    face_particle: np.ndarray   # (F,) int64
    face_area: np.ndarray       # (F,) exposed area [m^(dim-1)]
    face_bc: np.ndarray         # (F,) int64 index into names
    bc_kind: np.ndarray         # (B,) int64
    tab_t: np.ndarray           # (B, 2, M) table times [s]
    tab_v: np.ndarray           # (B, 2, M) table values
    tab_n: np.ndarray           # (B, 2) rows used
    hold_idx: np.ndarray        # (H,) held particles with a table
    hold_grp: np.ndarray        # (H,) their temperature boundary
    hold_t: np.ndarray          # (G, M)
    hold_v: np.ndarray          # (G, M)
    hold_n: np.ndarray          # (G,)
    temperature_range: tuple[float, float]  # every ambient and held table value [K]

    # ------------------------------------------------------------------ evaluation
    def power(self, T: np.ndarray, t: float) -> np.ndarray:
        """(N,) power [W] into each particle through its boundary faces at state T, time t."""
        p = np.zeros(T.shape[0])
        surface_heat_power(T, float(t), self.face_particle, self.face_area, self.face_bc, self.bc_kind,
                           self.tab_t, self.tab_v, self.tab_n, p)
        return p

    def area_by_boundary(self) -> dict[str, float]:
        """Total exposed area [m^(dim-1)] each boundary acts on."""
        tot = np.bincount(self.face_bc, weights=self.face_area, minlength=len(self.names))
        return {nm: float(a) for nm, a in zip(self.names, tot)}

    def linearised(self, T_lin: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(g, b): power P_i ~ g_i - b_i T_i [W, W/K] (radiation linearised about T_lin)."""
        n = T_lin.shape[0]
        g = np.zeros(n)
        b = np.zeros(n)
        surface_heat_linearised(T_lin, float(t), self.face_particle, self.face_area, self.face_bc, self.bc_kind,
                                self.tab_t, self.tab_v, self.tab_n, g, b)
        return g, b

    def apply_held(self, T: np.ndarray, t: float) -> None:
        apply_held_temperatures(T, float(t), self.hold_idx, self.hold_grp, self.hold_t, self.hold_v, self.hold_n)

    # ------------------------------------------------------------------ limits
    def max_loss_rate(self, heat_capacity: np.ndarray) -> float:
        """Largest b_i/(m_i c_i) [1/s] over the run's temperature range: what convection and
        (linearised) radiation add to the explicit operator's largest eigenvalue."""
        if self.face_particle.size == 0:
            return 0.0
        hi = self.temperature_range[1]
        b = np.zeros(heat_capacity.shape[0])
        for bi, kind in enumerate(self.bc_kind):
            sel = self.face_bc == bi
            c0 = float(self.tab_v[bi, 0, :self.tab_n[bi, 0]].max())
            if kind == KIND_CONVECTION:
                coef = c0
            elif kind == KIND_RADIATION:
                coef = 4.0 * c0 * STEFAN_BOLTZMANN * hi ** 3
            else:
                continue
            np.add.at(b, self.face_particle[sel], coef * self.face_area[sel])
        return float(np.max(b / heat_capacity))

    def stability_limit(self, conduction_limit: float, heat_capacity: np.ndarray) -> float:
        """Forward-Euler limit with the boundary losses: 2/(2/limit + max b/(m c)) [s]
        (A and the diagonal loss are symmetric in the m c inner product, so their largest
        eigenvalues add at most)."""
        lam = (2.0 / conduction_limit if np.isfinite(conduction_limit) and conduction_limit > 0 else 0.0)
        lam += self.max_loss_rate(heat_capacity)
        return np.inf if lam <= 0 else 2.0 / lam

    def heating_rates(self, heat_capacity: np.ndarray) -> tuple[float, float]:
        """(largest heating, largest cooling) rate [K/s] of prescribed fluxes (the band the
        instability watch widens by per unit time)."""
        up = np.zeros(heat_capacity.shape[0])
        down = np.zeros(heat_capacity.shape[0])
        for bi, kind in enumerate(self.bc_kind):
            if kind != KIND_HEAT_FLUX:
                continue
            sel = self.face_bc == bi
            vals = self.tab_v[bi, 0, :self.tab_n[bi, 0]]
            np.add.at(up, self.face_particle[sel], max(float(vals.max()), 0.0) * self.face_area[sel])
            np.add.at(down, self.face_particle[sel], max(-float(vals.min()), 0.0) * self.face_area[sel])
        return float(np.max(up / heat_capacity)), float(np.max(down / heat_capacity))

    # ------------------------------------------------------------------ stepping
    def explicit_steps(self, T, work, op, dt: float, nsteps: int, t0: float) -> tuple[float, float]:
        """Forward Euler from t0, T in place; returns (held energy, surface energy) [J]."""
        n = T.shape[0]
        rate = np.empty(n)
        power = np.empty(n)
        e_held, e_surf = explicit_heat_steps_surface(
            T, work, op.nbr, op.cnt, op.a, op.src, float(dt), int(nsteps), float(t0), op.heat_capacity,
            op.held_rows, self.hold_idx, self.hold_grp, self.hold_t, self.hold_v, self.hold_n,
            self.face_particle, self.face_area, self.face_bc, self.bc_kind, self.tab_t, self.tab_v, self.tab_n,
            rate, power)
        return float(e_held), float(e_surf)


def _faces_for(sbc, ps, sel: np.ndarray, faces, where: str, key: str, surface_normals=None, surface_area=None):
    """Faces of the selected free particles that a boundary acts on, and their areas."""
    fp, fd, fs, fa = faces
    keep = sel[fp] & ~ps.fixed[fp]
    if sbc.faces is not None:
        allowed = np.zeros(fp.shape[0], dtype=bool)
        for name in sbc.faces:
            d, s = SIDES[name]
            if d >= ps.dim:
                raise ConfigError(f"{where}: key '{key}.faces': side '{name}' does not exist in {ps.dim}D")
            allowed |= (fd == d) & (fs == s)
        keep &= allowed
    elif sbc.region.side is not None:
        d, s = SIDES[sbc.region.side]
        keep &= (fd == d) & (fs == s)
    area = fa.copy()
    if surface_normals is not None and sbc.faces is None:
        # mesh surface: the cell faces looking out through it (n . e_face > 0), weighted by that
        # projection and scaled so that they total the surface's true area. (On a staircase the
        # free cell faces undercount an inclined surface: at 45 deg they total 1/sqrt(2) of its
        # projections, since the cells of sphsolver.cells tile box unions, not staircases.)
        nrm = surface_normals[fp]
        e = np.where(fs == 1, 1.0, -1.0)
        proj = nrm[np.arange(fp.shape[0]), fd] * e
        keep &= proj > 1e-6
        area = fa * np.where(proj > 0, proj, 0.0)
        tot = float(area[keep].sum())
        if surface_area is not None and tot > 0:
            area = area * (surface_area / tot)
    return fp[keep], area[keep]


def build_boundary_conditions(scene, ps, where: str = "<scene>", select=None) -> ThermalBoundaryConditions | None:
    """Pack the scene's surface heat and time-dependent held temperatures; None when the scene has
    neither (the drivers then keep their plain kernels).

    ``select(region) -> (mask, normals or None, true area or None)``: region selection.
    """
    timed_holds = [i for i, tb in enumerate(scene.temperature_boundaries)
                   if not isinstance(tb.temperature, (int, float))]
    if not scene.surface_heat and not timed_holds:
        return None
    if select is None:
        from .particles import _select_region

        def select(region):
            if region.surface is not None or region.group is not None:
                from .geometry_mesh import select_mesh_region

                return select_mesh_region(region, ps.x, ps.body_id, ps.body_names, ps.meshes, ps.dx_p)
            return _select_region(region, ps.x, ps.body_id, ps.body_names, ps.dx_p, ps.dim), None, None
    faces = free_faces(ps.cell_ext)
    FP, FA, FB, tables, names, kinds = [], [], [], [], [], []
    lo, hi = [], []
    for b_i, sbc in enumerate(scene.surface_heat):
        key = f"surface_heat.{b_i}"
        try:
            sel, normals, true_area = select(sbc.region)
        except ConfigError as exc:
            raise ConfigError(f"{where}: key '{key}.region': {exc}") from None
        if not sel.any():
            raise ConfigError(f"{where}: key '{key}.region': boundary '{sbc.name}' selects no particle")
        fp, fa = _faces_for(sbc, ps, sel, faces, where, key, normals, true_area)
        if fp.size == 0:
            raise ConfigError(f"{where}: key '{key}': boundary '{sbc.name}' selects particles but none of them has "
                              f"a free (exposed) cell face{' on the chosen faces' if sbc.faces else ''}: surface "
                              f"heat acts on the body's outer surface (regions inside a body or on held "
                              f"particles receive none)")
        FP.append(fp)
        FA.append(fa)
        FB.append(np.full(fp.size, b_i))
        if sbc.kind == "heat_flux":
            item = [series_table(sbc.heat_flux), (np.zeros(1), np.zeros(1))]
        elif sbc.kind == "convection":
            item = [series_table(sbc.heat_transfer_coefficient), series_table(sbc.ambient_temperature)]
        else:
            item = [series_table(sbc.emissivity), series_table(sbc.ambient_temperature)]
        if sbc.kind != "heat_flux":
            lo.append(float(item[1][1].min()))
            hi.append(float(item[1][1].max()))
        tables.append(item)
        names.append(sbc.name)
        kinds.append(sbc.kind)
    tab_t, tab_v, tab_n = _pack(tables, 2) if tables else (np.zeros((0, 2, 1)), np.zeros((0, 2, 1)),
                                                           np.zeros((0, 2), np.int64))
    # held temperatures with tables: the last boundary that selects a particle holds it (as in
    # build_particles)
    group = np.full(ps.n, -1, dtype=np.int64)
    for i_b, tb in enumerate(scene.temperature_boundaries):
        sel = select(tb.region)[0]
        group[sel] = i_b
        tt, vv = series_table(tb.temperature)
        lo.append(float(vv.min()))
        hi.append(float(vv.max()))
    timed = np.zeros(ps.n, dtype=bool)
    for i_b in timed_holds:
        timed |= group == i_b
    hold_idx = np.flatnonzero(timed).astype(np.int64)
    remap = {g: k for k, g in enumerate(timed_holds)}
    hold_grp = np.array([remap[g] for g in group[hold_idx]], dtype=np.int64)
    ht, hv, hn = _pack([[series_table(scene.temperature_boundaries[g].temperature)] for g in timed_holds], 1) \
        if timed_holds else (np.zeros((0, 1, 1)), np.zeros((0, 1, 1)), np.zeros((0, 1), np.int64))
    lo.append(float(ps.T_init.min()))
    hi.append(float(ps.T_init.max()))
    return ThermalBoundaryConditions(
        names, kinds,
        np.concatenate(FP).astype(np.int64) if FP else np.zeros(0, np.int64),
        np.concatenate(FA) if FA else np.zeros(0),
        np.concatenate(FB).astype(np.int64) if FB else np.zeros(0, np.int64),
        np.array([KINDS[k] for k in kinds], dtype=np.int64), tab_t, tab_v, tab_n,
        hold_idx, hold_grp, ht[:, 0, :].copy(), hv[:, 0, :].copy(), hn[:, 0].copy(),
        (min(lo), max(hi)))


def run_implicit_bc(op, bcs: ThermalBoundaryConditions, T: np.ndarray, times: list[float], *, scheme: str,
                    dt: float | None, steps_per_output: int, on_output: Callable[[int, float, np.ndarray], None],
                    check: Callable[[np.ndarray, int, float], None] | None = None,
                    on_progress: Callable[[float], None] | None = None, ledger: dict | None = None) -> dict:
    """theta-scheme (as :func:`sphsolver.thermal.run_implicit`, Rannacher start for Crank-Nicolson)
    with surface heat and held-temperature tables:

        (M/h - theta (K - B1)) T1 = (M/h + (1-theta) (K - B0)) T0 + theta g1 + (1-theta) g0 + M s

    in rate form, where P = g - B T is the surface power at the step's end (1) and start (0) times,
    radiation linearised about T0. Held particles take their table value at the new time. The
    ledger's held and surface terms are the same theta-weighted powers, so the balance closes to
    the linear solve's round-off. The factorisation is reused while the step's matrix repeats
    (constant h and no radiation); radiation or a changing h refactorises every step.
    """
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    A = op.matrix()
    n = A.shape[0]
    I = sp.identity(n, format="csc")
    mc = op.heat_capacity
    inv_mc = np.where(mc > 0, 1.0 / np.where(mc > 0, mc, 1.0), 0.0)
    cache: dict = {}
    held = np.asarray(op.fixed, dtype=bool)

    def advance(T0, t0, h, theta):
        t1 = t0 + h
        g0, b0 = bcs.linearised(T0, t0)
        g1, b1 = bcs.linearised(T0, t1)
        key = (round(h, 15), theta, b1.tobytes())
        if key not in cache:
            if len(cache) > 8:
                cache.clear()
            lhs = (I - theta * h * (A - sp.diags(b1 * inv_mc))).tocsc()
            cache[key] = spla.splu(lhs, permc_spec="MMD_AT_PLUS_A")
        lu = cache[key]
        rhs = T0 + h * ((1 - theta) * (A @ T0 - b0 * inv_mc * T0) + op.src
                        + inv_mc * (theta * g1 + (1 - theta) * g0))
        Th = T0.copy()
        bcs.apply_held(Th, t1)
        rhs[held] = Th[held]
        T1 = lu.solve(rhs)
        if ledger is not None:
            ledger["boundary_J"] = ledger.get("boundary_J", 0.0) + h * (
                theta * op.boundary_power(T1) + (1 - theta) * op.boundary_power(T0))
            p_s = h * float(np.sum(theta * (g1 - b1 * T1) + (1 - theta) * (g0 - b0 * T0)))
            ledger["surface_J"] = ledger.get("surface_J", 0.0) + p_s
            ledger["boundary_J"] += p_s
        return T1

    steps, T = theta_steps(T, times, scheme=scheme, dt=dt, steps_per_output=steps_per_output, advance=advance,
                           on_output=on_output, check=check, on_progress=on_progress, ceil_tol=1e-12)
    return {"steps": steps, "factorisations": len(cache), "T": T}

