"""Turn a validated :class:`~sphsolver.scene.Scene` into particle arrays (SI units)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mdsph.cards import read_card
from mdsph.config import resolve_input_path
from mdsph.errors import ArtefactError, ConfigError

from .cells import cell_extents, cell_volumes, unique_pairs
from .scene import Region, Scene
from .time_tables import VelocitySchedule, series_value

THERMAL_KEYS = ("density", "specific_heat", "conductivity")


@dataclass
class ResolvedMaterial:
    name: str
    props: dict
    source: str  # "inline" or the card path
    card_sha256: str | None = None

    def get(self, key, default=None):
        v = self.props.get(key)
        return default if v is None else v

    @property
    def bulk_modulus(self) -> float | None:
        if self.props.get("bulk_modulus") is not None:
            return self.props["bulk_modulus"]
        E, nu = self.props.get("youngs_modulus"), self.props.get("poisson_ratio")
        if E is None or nu is None:
            return None
        return E / (3.0 * (1.0 - 2.0 * nu))

    @property
    def diffusivity(self) -> float:
        return self.props["conductivity"] / (self.props["density"] * self.props["specific_heat"])


@dataclass
class ParticleSet:
    dim: int
    dx: float
    h: float
    x: np.ndarray            # (N, dim) initial positions [m]
    vol: np.ndarray          # (N,) particle volume V = m/rho [m^dim]
    rho: np.ndarray          # (N,) density [kg/m^3]
    c: np.ndarray            # (N,) specific heat [J/(kg K)]
    k: np.ndarray            # (N,) conductivity [W/(m K)]
    body_id: np.ndarray      # (N,) index into body_names
    material_id: np.ndarray  # (N,) index into materials
    T_init: np.ndarray       # (N,) initial temperature [K]
    T_ref: np.ndarray        # (N,) stress-free reference temperature [K]
    fixed: np.ndarray        # (N,) bool: temperature held
    T_fixed: np.ndarray      # (N,) held temperature (nan where free) [K]
    bulk_modulus: np.ndarray  # (N,) K [Pa] (nan when unknown)
    alpha: np.ndarray        # (N,) thermal expansion [1/K] (nan when unknown)
    body_names: list[str]
    materials: list[ResolvedMaterial]
    probes: dict = field(default_factory=dict)   # name -> (indices, s along the line)
    # --- mechanics (filled when the scene solves mechanical physics) ---
    mech: np.ndarray | None = None          # (N,) bool: particle in the momentum equation
    youngs: np.ndarray | None = None        # (N,) E [Pa]
    nu: np.ndarray | None = None            # (N,) Poisson ratio
    shear: np.ndarray | None = None         # (N,) mu = E/(2(1+nu)) [Pa]
    yield_stress: np.ndarray | None = None  # (N,) [Pa] (inf when elastic)
    model: np.ndarray | None = None         # (N,) 0 linear, 1 nonlinear elastic, 2 elastic-plastic
    nl_a: np.ndarray | None = None          # (N,) a of sigma = a eps^2 + b eps + c [Pa]
    nl_b: np.ndarray | None = None          # (N,) b [Pa]
    v_init: np.ndarray | None = None        # (N, dim) initial velocity [m/s]
    v_fixed_mask: np.ndarray | None = None  # (N, dim) bool: component prescribed
    v_fixed: np.ndarray | None = None       # (N, dim) prescribed velocity [m/s]
    mass_scaling: float = 1.0
    dx_p: np.ndarray | None = None          # (N,) particle spacing of each particle's body [m]
    h_p: np.ndarray | None = None           # (N,) support radius h_over_dx x dx_p [m]
    cell_ext: np.ndarray | None = None      # (N, dim, 2) cell half-extents per axis (sphsolver.cells) [m]
    cell_vol: np.ndarray | None = None      # (N,) cell volume tiling the bodies (heat balance) [m^dim]
    meshes: dict = field(default_factory=dict)  # body index -> geometry_mesh.BodyMesh (mesh bodies)
    v_schedule: object = None               # time_tables.VelocitySchedule (time-dependent velocities)

    def __post_init__(self):
        if self.dx_p is None:
            self.dx_p = np.full(self.x.shape[0], float(self.dx))
        if self.h_p is None:
            self.h_p = np.full(self.x.shape[0], float(self.h))
        if self.cell_ext is None:
            self.cell_ext = cell_extents(self.x, self.dx_p)
        if self.cell_vol is None:
            self.cell_vol = cell_volumes(self.cell_ext)

    @property
    def n(self) -> int:
        return self.x.shape[0]


def _lattice(lower, upper, dx, exclude_upper=None):
    axes = []
    for d, (lo, hi) in enumerate(zip(lower, upper)):
        n = int(math.floor((hi - lo) / dx + 1e-6)) + 1
        pts = lo + dx * np.arange(n)
        if exclude_upper is not None and exclude_upper[d]:
            pts = pts[pts < hi - 1e-6 * dx]
        axes.append(pts)
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)


def resolve_material(name: str, mat, scene_path: Path | None) -> ResolvedMaterial:
    props: dict = {}
    source = "inline"
    sha = None
    if mat.card is not None:
        card_path = resolve_input_path(mat.card, scene_path, key=f"materials.{name}.card")
        try:
            props.update(read_card(card_path))
        except ArtefactError as exc:
            raise ConfigError(f"{scene_path}: key 'materials.{name}.card': {exc}") from None
        from mdsph.artefacts import sha256_file
        source, sha = str(card_path), sha256_file(card_path)
    for key, val in mat.model_dump(exclude={"card"}).items():
        if val is not None:
            props[key] = val
    return ResolvedMaterial(name, props, source, sha)


def _select_region(region: Region, x, body_id, body_names, dx, dim, meshes=None, at: str | None = None):
    """``dx``: scalar or per-particle spacing (a side region's layers are layers of that body);
    ``meshes``: body index -> :class:`~sphsolver.geometry_mesh.BodyMesh` (surface/group regions);
    ``at``: "file: key 'path'" prefixed to a mesh region's errors."""
    dx = np.asarray(dx, dtype=float)
    tol = 1e-6 * float(dx.min())
    if region.surface is not None or region.group is not None:
        from .geometry_mesh import select_mesh_region

        try:
            return select_mesh_region(region, x, body_id, body_names, meshes or {}, dx)[0]
        except ConfigError as exc:
            raise ConfigError(f"{at}: {exc}" if at else str(exc)) from None
    if region.box is not None:
        lo = np.asarray(region.box.lower) - tol
        hi = np.asarray(region.box.upper) + tol
        return np.all((x >= lo) & (x <= hi), axis=1)
    b = body_names.index(region.body)
    axis = "xyz".index(region.side[0])
    inb = body_id == b
    coord = x[:, axis]
    depth = (region.layers - 0.5) * (float(dx[inb].min()) if dx.ndim else float(dx))
    if region.side.endswith("min"):
        edge = coord[inb].min()
        return inb & (coord <= edge + depth)
    edge = coord[inb].max()
    return inb & (coord >= edge - depth)


def build_particles(scene: Scene, scene_path: Path | str | None = None) -> ParticleSet:
    """Fill the bodies, resolve materials, apply boundary regions, locate probes."""
    where = str(scene_path) if scene_path is not None else "<scene>"
    dim = scene.dimension
    dx = scene.resolution.dx
    h = scene.resolution.support
    mat_names = list(scene.materials)
    materials = [resolve_material(m, scene.materials[m], Path(scene_path) if scene_path else None)
                 for m in mat_names]
    for m in materials:
        for key in THERMAL_KEYS:
            v = m.props.get(key)
            if v is None:
                raise ConfigError(f"{where}: key 'materials.{m.name}.{key}': required for thermal physics "
                                  f"but missing (give it inline or in the card)")
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"{where}: key 'materials.{m.name}.{key}': got {v!r}; must be a positive number")

    xs, bid, mid, tinit, tref, dxs = [], [], [], [], [], []
    meshes: dict = {}
    for b_i, body in enumerate(scene.bodies):
        dx_b = dx
        if body.dx is not None:
            body_physics = body.physics if body.physics is not None else scene.physics
            if "mechanical" in scene.physics and "mechanical" in body_physics and body.dx != dx:
                raise ConfigError(f"{where}: key 'bodies.{b_i}.dx': got {body.dx:g} for body '{body.name}', which "
                                  f"solves mechanics; a body's own spacing is allowed only for thermal-only bodies "
                                  f"(physics: [thermal]); mechanical bodies use resolution.dx = {dx:g}")
            dx_b = float(body.dx)
        if body.mesh is not None:
            from .geometry_mesh import fill_mesh_body, load_body_mesh

            meshes[b_i] = load_body_mesh(body.mesh, dim, scene_path, f"bodies.{b_i}.mesh")
            pts = fill_mesh_body(meshes[b_i], dx_b, where, f"bodies.{b_i}.mesh", body.name,
                                 body.exclude_upper)
        else:
            flat = [ax for ax, lo, hi in zip("xyz", body.box.lower, body.box.upper) if hi - lo < dx_b * (1 - 1e-6)]
            if flat:
                raise ConfigError(f"{where}: key 'bodies.{b_i}.box': body '{body.name}' is thinner than one particle "
                                  f"spacing along {', '.join(flat)} (lower {body.box.lower}, upper {body.box.upper}, "
                                  f"dx {dx_b:g}); a body needs at least two particles along every axis")
            pts = _lattice(body.box.lower, body.box.upper, dx_b, body.exclude_upper)
            if pts.shape[0] == 0:
                raise ConfigError(f"{where}: key 'bodies.{b_i}.box': body '{body.name}' holds no particle")
        xs.append(pts)
        n = pts.shape[0]
        dxs.append(np.full(n, dx_b))
        bid.append(np.full(n, b_i))
        mid.append(np.full(n, mat_names.index(body.material)))
        tinit.append(np.full(n, body.initial_temperature))
        tref.append(np.full(n, body.reference_temperature or body.initial_temperature))
    x = np.concatenate(xs)
    dx_p = np.concatenate(dxs)
    h_p = np.where(dx_p == dx, h, dx_p * (h / dx))      # exactly h on the scene's own lattice
    body_id = np.concatenate(bid).astype(np.int32)
    material_id = np.concatenate(mid).astype(np.int32)
    if len(scene.bodies) > 1:
        pairs = np.stack(unique_pairs(x, 0.5 * float(dx_p.min())), axis=1)
        clash = pairs[body_id[pairs[:, 0]] != body_id[pairs[:, 1]]] if len(pairs) else pairs
        if len(clash):
            a, b = body_id[clash[0, 0]], body_id[clash[0, 1]]
            raise ConfigError(
                f"{where}: key 'bodies': bodies '{scene.bodies[a].name}' and '{scene.bodies[b].name}' overlap "
                f"({len(clash)} particle pairs closer than dx/2, first at {x[clash[0, 0]].tolist()}); "
                f"bodies must not share space (leave one dx between their boxes)")
    n = x.shape[0]
    rho = np.array([materials[m].props["density"] for m in material_id])
    c = np.array([materials[m].props["specific_heat"] for m in material_id])
    k = np.array([materials[m].props["conductivity"] for m in material_id])
    K = np.array([materials[m].bulk_modulus if materials[m].bulk_modulus is not None else np.nan
                  for m in range(len(materials))])[material_id]
    alpha = np.array([materials[m].get("thermal_expansion", np.nan) for m in range(len(materials))])[material_id]
    vol = dx_p ** dim

    fixed = np.zeros(n, dtype=bool)
    T_fixed = np.full(n, np.nan)
    T_init = np.concatenate(tinit)
    body_names = [b.name for b in scene.bodies]
    for i_b, tb in enumerate(scene.temperature_boundaries):
        sel = _select_region(tb.region, x, body_id, body_names, dx_p, dim, meshes,
                             at=f"{where}: key 'temperature_boundaries.{i_b}.region'")
        if not sel.any():
            raise ConfigError(f"{where}: key 'temperature_boundaries.{i_b}.region': boundary '{tb.name}' "
                              f"selects no particle (check the box or side against the bodies)")
        fixed |= sel
        T_fixed[sel] = series_value(tb.temperature, 0.0)   # a table: its value at t = 0
    for b_i, body in enumerate(scene.bodies):              # per-region initial conditions, in order
        for i_c, ic in enumerate(body.initial_conditions):
            if ic.temperature is None:
                continue
            sel = _select_region(ic.region, x, body_id, body_names, dx_p, dim, meshes,
                                 at=f"{where}: key 'bodies.{b_i}.initial_conditions.{i_c}.region'") & (body_id == b_i)
            if not sel.any():
                raise ConfigError(f"{where}: key 'bodies.{b_i}.initial_conditions.{i_c}.region': selects no "
                                  f"particle of body '{body.name}'")
            T_init[sel] = ic.temperature
    T_init = np.where(fixed, T_fixed, T_init)

    ps = ParticleSet(dim, dx, h, x, vol, rho, c, k, body_id, material_id, T_init,
                     np.concatenate(tref), fixed, T_fixed, K, alpha, body_names, materials, dx_p=dx_p, h_p=h_p,
                     meshes=meshes)
    if "mechanical" in scene.physics:
        _mechanics(scene, ps, where)
    lo, hi = x.min(axis=0), x.max(axis=0)
    for i_p, p in enumerate(scene.probes):
        if p.kind == "point":
            pt = np.asarray(p.point, dtype=float)
            dist = np.linalg.norm(x - pt, axis=1)
            j = int(np.argmin(dist))
            if dist[j] > dx_p[j] * 1.0 + 1e-12:
                raise ConfigError(f"{where}: key 'probes.{i_p}.point': {p.point} is outside the bodies "
                                  f"(nearest particle {dist[j]:.3g} m away; domain {lo.tolist()}..{hi.tolist()})")
            ps.probes[p.name] = (np.array([j]), np.array([0.0]))
            continue
        a = np.asarray(p.start, dtype=float)
        b = np.asarray(p.end, dtype=float)
        ab = b - a
        L = float(np.linalg.norm(ab))
        if L == 0:
            raise ConfigError(f"{where}: key 'probes.{i_p}': start and end coincide")
        s = (x - a) @ ab / L
        perp = np.linalg.norm((x - a) - np.outer(s, ab / L), axis=1)
        tol = p.tolerance if p.tolerance is not None else 0.5 * dx_p
        sel = np.nonzero((perp <= tol + 1e-12 * dx) & (s >= -1e-9) & (s <= L + 1e-9))[0]
        if sel.size == 0:
            raise ConfigError(f"{where}: key 'probes.{i_p}': line probe '{p.name}' from {p.start} to {p.end} "
                              f"meets no particle (domain {lo.tolist()}..{hi.tolist()})")
        order = np.argsort(s[sel], kind="stable")
        ps.probes[p.name] = (sel[order], s[sel][order])
    for i_s, hs in enumerate(scene.heat_sources):
        pos = np.asarray(hs.position)
        if np.any(pos < lo - h) or np.any(pos > hi + h):
            raise ConfigError(f"{where}: key 'heat_sources.{i_s}.position': {hs.position} is outside the "
                              f"bodies (domain {lo.tolist()}..{hi.tolist()})")
    return ps


MODEL_IDS = {"linear_elastic": 0, "nonlinear_elastic": 1, "elastic_plastic": 2}


def _mechanics(scene: Scene, ps: ParticleSet, where: str) -> None:
    """Fill the mechanical arrays; apply mass scaling to mechanical bodies."""
    n, dim = ps.n, ps.dim
    mat_names = list(scene.materials)
    mech_body = np.array(["mechanical" in (b.physics or scene.physics) for b in scene.bodies])
    mech = mech_body[ps.body_id]
    E = np.full(n, np.nan)
    nu = np.zeros(n)
    ys = np.full(n, np.inf)
    model = np.zeros(n, dtype=np.int8)
    nl_a = np.zeros(n)
    nl_b = np.zeros(n)
    for mi, m in enumerate(ps.materials):
        sel = (ps.material_id == mi) & mech
        if not sel.any():
            continue
        mdef = scene.materials[mat_names[mi]]
        for key in ("youngs_modulus", "poisson_ratio"):
            if m.props.get(key) is None:
                raise ConfigError(f"{where}: key 'materials.{m.name}.{key}': required for mechanical "
                                  f"physics but missing (give it inline or in the card)")
        if m.props.get("thermal_expansion") is None:
            raise ConfigError(f"{where}: key 'materials.{m.name}.thermal_expansion': required for "
                              f"mechanical physics (0 for none)")
        E[sel] = m.props["youngs_modulus"]
        nu[sel] = m.props["poisson_ratio"]
        model[sel] = MODEL_IDS[mdef.model]
        if mdef.model == "elastic_plastic":
            if m.props.get("yield_stress") is None:
                raise ConfigError(f"{where}: key 'materials.{m.name}.yield_stress': required by model "
                                  f"elastic_plastic")
            ys[sel] = m.props["yield_stress"]
        if mdef.model == "nonlinear_elastic":
            fit = m.props.get("stress_strain")
            if not isinstance(fit, dict) or fit.get("a") is None or fit.get("b") is None:
                raise ConfigError(f"{where}: key 'materials.{m.name}.model': nonlinear_elastic needs a card "
                                  f"with a 'stress_strain' fit (sigma = a eps^2 + b eps + c)")
            nl_a[sel] = float(fit["a"])
            nl_b[sel] = float(fit["b"])
    s = float(scene.numerics.mass_scaling)
    if s != 1.0:
        ps.rho = np.where(mech, ps.rho * s, ps.rho)
        ps.k = np.where(mech, ps.k * s, ps.k)
    ps.mass_scaling = s
    ps.mech = mech
    ps.youngs = np.where(mech, E, 0.0)
    ps.nu = nu
    ps.shear = np.where(mech, ps.youngs / (2.0 * (1.0 + nu)), 0.0)
    ps.alpha = np.where(np.isfinite(ps.alpha), ps.alpha, 0.0)
    ps.yield_stress = ys
    ps.model = model
    ps.nl_a, ps.nl_b = nl_a, nl_b
    v0 = np.zeros((n, dim))
    for b_i, body in enumerate(scene.bodies):
        if body.initial_velocity is not None:
            v0[ps.body_id == b_i] = body.initial_velocity
    for b_i, body in enumerate(scene.bodies):
        for i_c, ic in enumerate(body.initial_conditions):
            if ic.velocity is not None:
                sel = _select_region(ic.region, ps.x, ps.body_id, ps.body_names, ps.dx_p, dim, ps.meshes)
                v0[sel & (ps.body_id == b_i)] = ic.velocity
    v0[~mech] = 0.0
    ps.v_init = v0
    mask = np.zeros((n, dim), dtype=bool)
    vals = np.zeros((n, dim))
    schedule = []
    for i_b, vb in enumerate(scene.velocity_boundaries):
        sel = _select_region(vb.region, ps.x, ps.body_id, ps.body_names, ps.dx_p, dim, ps.meshes,
                             at=f"{where}: key 'velocity_boundaries.{i_b}.region'") & mech
        if not sel.any():
            raise ConfigError(f"{where}: key 'velocity_boundaries.{i_b}.region': boundary '{vb.name}' "
                              f"selects no mechanical particle")
        f0 = 1.0 if vb.scale is None else series_value(vb.scale, 0.0)
        for d, comp in enumerate(vb.velocity):
            if comp is not None:
                mask[sel, d] = True
                vals[sel, d] = comp * f0
        if vb.scale is not None:
            schedule.append((np.flatnonzero(sel), vb.velocity, vb.scale))
    ps.v_fixed_mask, ps.v_fixed = mask, vals
    if schedule:
        ps.v_schedule = VelocitySchedule(schedule)
    ps.v_init = np.where(mask, vals, v0)
