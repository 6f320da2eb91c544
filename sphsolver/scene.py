"""The scene model: what a ``simulate`` config declares (validated on load).

Units are SI throughout: lengths in m, times in s, temperatures in K, conductivity in
W/(m K), density in kg/m^3, specific heat in J/(kg K), moduli in Pa, power in W (per unit
depth^(3-d) in 1D/2D: W/m^2 in 1D, W/m in 2D).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Literal, Optional, Union

from pydantic import Field, PositiveFloat, PositiveInt, field_validator, model_validator

from mdsph.config import InputPathField, SafeName, StrictModel, TimeWindow, check_unique_names


class Resolution(StrictModel):
    dx: PositiveFloat = Field(description="initial particle spacing Delta p [m]")
    h: Optional[PositiveFloat] = Field(
        None, description="kernel support radius [m] (the paper's smoothing length; Lucy kernel is zero beyond h)")
    h_over_dx: Optional[PositiveFloat] = Field(None, description="alternative to h: support radius / dx")

    @model_validator(mode="after")
    def _one_h(self):
        if (self.h is None) == (self.h_over_dx is None):
            raise ValueError("give exactly one of 'h' (support radius, m) or 'h_over_dx'")
        ratio = self.support / self.dx
        if ratio <= 1.0:
            raise ValueError(f"the support radius h = {self.support:g} m must exceed dx = {self.dx:g} m "
                             f"(h/dx = {ratio:.3g}; use 1.2 to 2.5, the paper uses 1.8)")
        if ratio > 4.0:
            raise ValueError(f"h/dx = {ratio:.3g} is outside the supported range (1, 4]")
        return self

    @property
    def support(self) -> float:
        return self.h if self.h is not None else self.h_over_dx * self.dx


class Material(StrictModel):
    card: Optional[Path] = InputPathField(None, description="material card JSON (mdsph.material_card); inline keys override it")
    density: Optional[PositiveFloat] = Field(None, description="rho [kg/m^3]")
    specific_heat: Optional[PositiveFloat] = Field(None, description="c_v [J/(kg K)]")
    conductivity: Optional[PositiveFloat] = Field(None, description="kappa [W/(m K)]")
    youngs_modulus: Optional[PositiveFloat] = Field(None, description="E [Pa] (thermal stress output, mechanics)")
    poisson_ratio: Optional[float] = Field(None, gt=-1.0, lt=0.5, description="nu, -1 < nu < 0.5")
    bulk_modulus: Optional[PositiveFloat] = Field(None, description="K [Pa]; default E/(3(1-2 nu))")
    thermal_expansion: Optional[float] = Field(None, ge=0.0, description="linear expansion coefficient alpha [1/K]")
    yield_stress: Optional[PositiveFloat] = Field(None, description="J2 yield stress [Pa] (model elastic_plastic)")
    model: Literal["linear_elastic", "nonlinear_elastic", "elastic_plastic"] = Field(
        "linear_elastic", description="mechanical model: nonlinear_elastic uses E(eps) = 2 a eps + b of the card's stress_strain fit")


class Box(StrictModel):
    lower: list[float] = Field(description="lower corner [m], one value per dimension")
    upper: list[float] = Field(description="upper corner [m], one value per dimension")

    @model_validator(mode="after")
    def _ordered(self):
        if len(self.lower) != len(self.upper):
            raise ValueError("'lower' and 'upper' need the same number of coordinates")
        for a, b in zip(self.lower, self.upper):
            if not (math.isfinite(a) and math.isfinite(b)):
                raise ValueError("box corners must be finite numbers")
            if b < a:
                raise ValueError(f"upper {self.upper} is below lower {self.lower}")
        return self


class MeshGeometry(StrictModel):
    """A body's shape from a mesh file (read with meshio; see docs/scenes.md and
    sphsolver/geometry_mesh.py): a closed triangulated surface (STL, or the triangles of a
    MSH/VTU/OBJ file without volume cells) is filled by a point-in-solid test; a volume mesh
    (tetrahedra/hexahedra; triangles/quads in 2D) by a point-in-cell test."""

    file: Path = InputPathField(description="mesh file (.stl, .msh, .vtu, .obj, ...)")
    scale: Union[PositiveFloat, list[PositiveFloat]] = Field(
        1.0, description="scale factor(s) applied first (e.g. 1e-3 for a CAD export in mm)")
    rotate_deg: Optional[list[float]] = Field(
        None, description="rotations [deg] about x, y, z (3D; applied in that order, after scale) or one angle (2D)")
    translate: Optional[list[float]] = Field(None, description="translation [m] applied last")
    volume_groups: Optional[list[str]] = Field(
        None, description="volume mesh: fill only the cells of these physical groups (default: every cell)")


class Body(StrictModel):
    name: str = Field(description="body name (unique)")
    material: str = Field(description="key into 'materials'")
    box: Optional[Box] = Field(None, description="filled with a regular lattice: lower + i*dx while <= upper")
    mesh: Optional[MeshGeometry] = Field(
        None, description="instead of 'box': the lattice points x = i dx (origin at 0, so faces on multiples of dx "
                          "meet other bodies as boxes do) inside this mesh (docs/scenes.md)")
    exclude_upper: Optional[list[bool]] = Field(
        None, description="per axis: leave out the lattice points on the upper face (x < upper), so two "
                          "bodies can share a face whatever dx is")
    initial_temperature: PositiveFloat = Field(description="T at t = 0 [K]")
    initial_conditions: list["InitialCondition"] = Field(
        default_factory=list, description="per-region initial temperature / velocity overriding the body's (in order)")
    reference_temperature: Optional[PositiveFloat] = Field(
        None, description="stress-free temperature T0 of the thermal stress -3K alpha (T - T0) [K]; default initial_temperature")
    physics: Optional[list[Literal["thermal", "mechanical"]]] = Field(
        None, description="physics solved on this body (default: the scene's physics); e.g. [thermal] for an insulating layer")
    initial_velocity: Optional[list[float]] = Field(None, description="initial velocity [m/s]")
    dx: Optional[PositiveFloat] = Field(
        None, description="this body's particle spacing [m] (default resolution.dx), for thermal-only bodies: a "
                          "finer lattice where a steep temperature front needs it (support h = h_over_dx x dx; "
                          "pairs across bodies use h_ij = (h_i + h_j)/2)")

    @model_validator(mode="after")
    def _one_shape(self):
        if (self.box is None) == (self.mesh is None):
            raise ValueError(f"body '{self.name}': give exactly one of 'box' or 'mesh'")
        return self


class Region(StrictModel):
    """Particles selected by a box (inclusive, with a 1e-6 dx tolerance), by the side of a body,
    or by a named surface / physical group of a body's mesh."""

    box: Optional[Box] = Field(None, description="select particles inside this box")
    body: Optional[str] = Field(None, description="with 'side', 'surface' or 'group': the body selected from")
    side: Optional[Literal["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"]] = Field(
        None, description="the outermost particle layer(s) of 'body' on that side")
    layers: PositiveInt = Field(1, description="with 'side': how many particle layers")
    surface: Optional[str] = Field(
        None, description="a named surface (physical group of boundary cells, or 'all' for the whole boundary) of "
                          "'body''s mesh: the particles within 'distance' of it")
    distance: Optional[PositiveFloat] = Field(
        None, description="with 'surface': selection distance [m] (default 0.99 dx: the particles next to the surface)")
    group: Optional[str] = Field(None, description="a physical volume group of 'body''s volume mesh: the particles inside its cells")

    @model_validator(mode="after")
    def _one(self):
        given = [k for k in ("box", "side", "surface", "group") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of 'box', 'side' (with 'body'), 'surface' (with 'body') or "
                             f"'group' (with 'body'); got {', '.join(given) or 'none'}")
        if self.box is None and self.body is None:
            raise ValueError(f"'{given[0]}' needs 'body'")
        if self.distance is not None and self.surface is None:
            raise ValueError("'distance' goes with 'surface'")
        return self


#: a value that may change in time: a number, or a table [[t0, v0], [t1, v1], ...] (t in s,
#: increasing) interpolated linearly and held constant before the first and after the last row
TimeSeries = Union[float, list[list[float]]]


def check_time_series(value, what: str) -> None:
    """Raise ValueError naming ``what`` unless ``value`` is a number or a valid (t, value) table."""
    if isinstance(value, (int, float)):
        if not math.isfinite(value):
            raise ValueError(f"{what}: must be finite")
        return
    if len(value) == 0:
        raise ValueError(f"{what}: a table needs at least one [t, value] row")
    ts = []
    for row in value:
        if len(row) != 2 or not all(math.isfinite(v) for v in row):
            raise ValueError(f"{what}: every table row is [t, value] (two finite numbers); got {row}")
        ts.append(row[0])
    if any(b <= a for a, b in zip(ts, ts[1:])):
        raise ValueError(f"{what}: table times must increase strictly; got {ts}")


def series_min_max(value) -> tuple[float, float]:
    if isinstance(value, (int, float)):
        return float(value), float(value)
    vals = [r[1] for r in value]
    return float(min(vals)), float(max(vals))


SURFACE_HEAT_FIELDS = {"heat_flux": ("heat_flux",), "convection": ("heat_transfer_coefficient", "ambient_temperature"),
                       "radiation": ("emissivity", "ambient_temperature")}


class SurfaceHeatBoundary(StrictModel):
    """Heat exchanged through the free cell faces of a region's particles (docs/thermal-solver.md):
    heat_flux q (W/m^2 into the body), convection h (T_inf - T), radiation eps sigma (T_inf^4 - T^4);
    each value a number or a (t, value) table."""

    name: str
    kind: Literal["heat_flux", "convection", "radiation"]
    region: Region
    faces: Optional[list[Literal["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"]]] = Field(
        None, description="which free cell faces of the selected particles take part (default: the region's side, "
                          "the faces looking away from a mesh surface's solid, or every free face)")
    heat_flux: Optional[TimeSeries] = Field(None, description="kind heat_flux: q [W/m^2], positive into the body")
    heat_transfer_coefficient: Optional[TimeSeries] = Field(None, description="kind convection: h [W/(m^2 K)] >= 0")
    emissivity: Optional[TimeSeries] = Field(None, description="kind radiation: eps in [0, 1]")
    ambient_temperature: Optional[TimeSeries] = Field(None, description="convection/radiation: T_inf [K] > 0")

    @model_validator(mode="after")
    def _fields(self):
        need = SURFACE_HEAT_FIELDS[self.kind]
        for key in ("heat_flux", "heat_transfer_coefficient", "emissivity", "ambient_temperature"):
            val = getattr(self, key)
            if key in need and val is None:
                raise ValueError(f"[key {key}] kind {self.kind} needs '{key}' (it takes {', '.join(need)})")
            if key not in need and val is not None:
                raise ValueError(f"[key {key}] kind {self.kind} does not take '{key}' (it takes {', '.join(need)})")
            if val is not None:
                check_time_series(val, key)
                lo, hi = series_min_max(val)
                if key == "heat_transfer_coefficient" and lo < 0:
                    raise ValueError("[key heat_transfer_coefficient] h must be >= 0")
                if key == "emissivity" and (lo < 0 or hi > 1):
                    raise ValueError("[key emissivity] eps must lie in [0, 1]")
                if key == "ambient_temperature" and lo <= 0:
                    raise ValueError("[key ambient_temperature] T_inf must be > 0 K")
        return self


class InitialCondition(StrictModel):
    """Initial temperature and/or velocity of a region's particles (overrides the body's)."""

    region: Region
    temperature: Optional[PositiveFloat] = Field(None, description="T at t = 0 [K]")
    velocity: Optional[list[float]] = Field(None, description="v at t = 0 [m/s] (mechanical particles)")

    @model_validator(mode="after")
    def _some(self):
        if self.temperature is None and self.velocity is None:
            raise ValueError("an initial condition needs 'temperature' and/or 'velocity'")
        return self


Body.model_rebuild()


class TemperatureBoundary(StrictModel):
    name: str
    region: Region
    temperature: TimeSeries = Field(
        description="held temperature [K] (from t = 0): a number, or a table [[t, T], ...] (linear in time)")

    @model_validator(mode="after")
    def _positive(self):
        check_time_series(self.temperature, "temperature")
        if series_min_max(self.temperature)[0] <= 0:
            raise ValueError("held temperatures must be > 0 K")
        return self


class VelocityBoundary(StrictModel):
    name: str
    region: Region
    velocity: list[Optional[float]] = Field(
        description="prescribed velocity components [m/s]; null leaves a component free (0 = fixed displacement)")
    scale: Optional[TimeSeries] = Field(
        None, description="time factor f(t) (a number or a table [[t, f], ...], linear in time): the prescribed "
                          "velocity is f(t) x velocity, so the displacement is velocity x the integral of f")

    @model_validator(mode="after")
    def _scale(self):
        if self.scale is not None:
            check_time_series(self.scale, "scale")
        return self


class HeatSource(StrictModel):
    name: str
    position: list[float] = Field(description="R_s [m]")
    power: float = Field(description="Q_s [W] in 3D, [W/m] in 2D, [W/m^2] in 1D (negative: a sink)")


class TimeControl(TimeWindow):
    dt: Union[Literal["auto"], PositiveFloat] = Field("auto", description="time step [s] or 'auto'")
    dt_fraction: float = Field(0.5, gt=0.0, le=1.0,
                               description="explicit 'auto': fraction of the computed stability limit")
    force_dt: bool = Field(False, description="run a user dt above the stability limit anyway")
    integrator: Literal["explicit", "implicit"] = Field(
        "explicit", description="explicit forward Euler, or implicit (static particles only)")
    implicit_scheme: Literal["crank_nicolson", "backward_euler"] = Field(
        "crank_nicolson", description="implicit scheme (Crank-Nicolson starts with 4 backward-Euler quarter steps)")
    implicit_steps_per_output: PositiveInt = Field(
        20, description="implicit 'auto': uniform steps per output interval (CN error <= 0.03 K on the paper plate at 20)")
    mechanics: Literal["auto", "quasi_static", "dynamic"] = Field(
        "dynamic", description="mechanical scenes: 'dynamic' explicit leapfrog with inertia; 'quasi_static' static "
                            "equilibrium of the same discrete momentum balance at every thermal macro-step "
                            "(numerics.quasi_static); 'auto' quasi-static when the loading time (thermal diffusion "
                            "time of the smallest mechanical body, L/|v| of prescribed velocities; 0 with an initial "
                            "velocity) exceeds numerics.quasi_static.auto_ratio wave transit times, else dynamic")


class Probe(StrictModel):
    name: SafeName = Field(description="probe name (an HDF5 group and plot file name)")
    kind: Literal["line", "point"] = "line"
    start: Optional[list[float]] = Field(None, description="line start [m]")
    end: Optional[list[float]] = Field(None, description="line end [m]")
    point: Optional[list[float]] = Field(None, description="point [m] (nearest particle)")
    tolerance: Optional[PositiveFloat] = Field(None, description="max distance from the line [m]; default 0.5 dx")

    @model_validator(mode="after")
    def _shape(self):
        if self.kind == "line" and (self.start is None or self.end is None):
            raise ValueError("a line probe needs 'start' and 'end'")
        if self.kind == "point" and self.point is None:
            raise ValueError("a point probe needs 'point'")
        return self


#: smallest support ratio accepted for mechanical scenes (docs/tmc-sph.md)
MECHANICS_MIN_H_OVER_DX = 1.5


class QuasiStatic(StrictModel):
    """time.mechanics quasi_static: kinetic-damping dynamic relaxation to equilibrium per macro-step."""

    temperature_increment: PositiveFloat = Field(
        10.0, description="load increment: a new equilibrium once a mechanical particle's temperature moved this much "
                         "[K] (and at every output); a heat step that moves it more is split into equal temperature "
                         "sub-increments")
    residual_tolerance: PositiveFloat = Field(
        1e-3, description="equilibrium reached when max_i |f_i| h / sigma_ref is below this (f_i: out-of-balance "
                          "force density at rest, sigma_ref: largest in-plane stress magnitude); with the increment "
                          "return mapping this sets the plastic field's accuracy (bare plate: 1e-3 0.5-0.7 %, 2e-3 1.1 %, "
                          "1e-2 4.4 % of the von Mises peak: docs/speed-accuracy.md)")
    max_relaxation_steps: PositiveInt = Field(20000, description="relaxation steps per macro-step at most")
    cfl: float = Field(0.3, gt=0.0, le=1.0, description="pseudo-time step of the relaxation: cfl h / c")
    predictor_steps: int = Field(20, ge=0, description="pseudo-steps driving the extrapolated displacement increment "
                                                       "before each relaxation (0: relax from rest; 20 halves the "
                                                       "relaxation steps at residual 1e-3 on the plates)")
    predictor_factor: float = Field(1.0, gt=0.0, le=1.0, description="fraction of the extrapolated increment driven")
    ramp_transits: float = Field(
        0.0, ge=0.0, description="each temperature sub-increment is ramped in linearly over this many wave transit "
                                 "times of kinetic-damping relaxation before its relaxation (0: applied at once). "
                                 "The jump's overshoot is a path error of the plastic field: at dx 10 mm, dT 2 K, "
                                 "3 transits take the bare plate's von Mises from 5.4 % to 0.6 % of a converged "
                                 "dynamic run, at 2x the steps (docs/speed-accuracy.md)")
    shock_transits: float = Field(
        3.0, ge=0.0, description="the step load at t = 0 (held faces, initial temperature away from T0) runs this many "
                                 "wave transit times of plain explicit dynamics before its relaxation (its overshoot "
                                 "and plastic flow are dynamic); 0: relax it quasi-statically")
    return_mapping: Literal["increment", "path"] = Field(
        "increment", description="J2 return of the elastic-perfectly plastic solid: 'increment' returns each load "
                                 "increment's elastic trial stress once, at its equilibrium (return mapping, as an "
                                 "implicit solver does: the equilibrium does not depend on the relaxation's "
                                 "pseudo-time path); 'path' returns at every relaxation step (the relaxation's "
                                 "overshoot then flows plastically: docs/speed-accuracy.md)")
    return_substeps: int = Field(
        0, ge=0, description="return_mapping increment: the return along the increment's straight stress path, "
                             "0: its exact solution (default), N >= 1: in N radially returned pieces (1: backward "
                             "Euler; the pieces converge to the exact path at first order)")
    frozen_correction: bool = Field(
        True, description="the momentum sum's per-particle correction B_i (numerics.momentum_correction particle) "
                          "recomputed once per check_steps relaxation steps instead of at every one (one neighbour "
                          "sweep less a step; the residual check always uses the current B_i, so the equilibrium "
                          "is the same to the tolerance: docs/speed-accuracy.md)")
    check_steps: PositiveInt = Field(25, description="relaxation steps between residual checks")
    heat_chunk: PositiveInt = Field(1, description="heat sub-steps between macro-step checks")
    strict: bool = Field(False, description="raise when a macro-step misses the tolerance (else recorded in the summary)")
    auto_ratio: PositiveFloat = Field(100.0, description="time.mechanics auto: loading time / transit time above which "
                                                         "the mechanics is quasi-static")


class Numerics(StrictModel):
    laplacian: Literal["conservative", "corrected", "paper"] = Field(
        "conservative", description="heat conduction operator: 'conservative' (default): symmetric pair conductances, "
        "finite-volume consistent for quadratic fields on particle cells that tile the bodies (energy conserved to "
        "round-off, no lattice or free-face bias); 'corrected': per-particle tensor correction (accurate, not "
        "conservative at free faces; kept for comparison); 'paper': the plain Cleary-Monaghan sum on uniform "
        "lattice volumes (= LAMMPS sph/heatconduction)")
    threads: Optional[PositiveInt] = Field(None, description="numba threads (default: all cores)")
    chunk_steps: PositiveInt = Field(200, description="explicit steps per compiled chunk between progress/instability checks")
    beta1: float = Field(0.5, ge=0.0, description="artificial viscosity, linear term (paper: 0.5)")
    beta2: float = Field(0.5, ge=0.0, description="artificial viscosity, quadratic term (paper: 0.5)")
    artificial_pressure: float = Field(0.0, ge=0.0, description="gamma of Monaghan's artificial pressure (0: off; the paper gives no value)")
    gradient_correction: bool = Field(
        True, description="normalise the velocity gradient by M_i^-1 (exact for linear fields, also at free surfaces); false: the paper's plain sums")
    momentum_correction: Literal["lattice", "particle", "none"] = Field(
        "particle", description="kernel-gradient correction of the momentum sum (applied with gradient_correction; the "
                                "paper's plain sums, gradient_correction false, stay as printed): 'particle' (default): "
                                "each particle's own M_i^-1, held particles the mean of their free neighbours' (right "
                                "stiffness at free faces: the P-wave front within 1% in 1D/2D/3D; a clamped strip's "
                                "stress -0.11% in 2D, -0.15% in 3D; +21-29% per step); 'lattice': one global factor, the "
                                "moment of a full neighbourhood (exact in the interior, soft at free faces: a 3D bar's "
                                "front -2.9% at 41 particles, -5.5% at 21); 'none': the plain sum (+2.6% in 2D, +0.8% in "
                                "1D at h/dx 1.8); docs/tmc-sph.md. true/false are read as 'lattice'/'none' (the earlier "
                                "boolean key)")

    @field_validator("momentum_correction", mode="before")
    @classmethod
    def _momentum_correction_bool(cls, v):
        if isinstance(v, bool):      # the key was a boolean before 'particle' existed
            return "lattice" if v else "none"
        return v
    damping: float = Field(0.0, ge=0.0, description="mass-proportional velocity damping [1/s] (dynamic relaxation for quasi-static runs; 0 = off)")
    cfl: float = Field(0.3, gt=0.0, le=1.0, description="c_s of the paper's CFL dt <= c_s h/(c + |v|)")
    skin: float = Field(0.1, ge=0.0, le=1.0, description="neighbour-list skin as a fraction of h; lists rebuilt when a particle moved skin/2")
    mass_scaling: float = Field(1.0, ge=1.0, description="density and conductivity of mechanical bodies multiplied by s (diffusivity kept)")
    inertia_scaling: float = Field(
        1.0, ge=1.0, description="mechanics-only mass scaling s_m: accelerations / s_m, wave speed / sqrt(s_m); the heat "
                                 "equation keeps its densities. With damping: dynamic relaxation for quasi-static runs")
    heat_configuration: Literal["reference", "current"] = Field(
        "reference", description="coupled runs: conduction evaluated on the initial (reference: linear thermoelasticity, "
                                 "the paper's Eq. temp) or the deformed (current) configuration")
    heat_coupling: Literal["continuous", "stepped"] = Field(
        "continuous", description="coupled dynamic runs whose heat step spans several mechanical steps: 'continuous' "
                                  "(default): each forward-Euler heat step's temperature change is applied at its constant "
                                  "rate over the mechanical steps it spans (the solid sees a smooth thermal load; "
                                  "the temperature at the heat step's end is the same); 'stepped': the whole change at "
                                  "the heat step's end (each heat step a small thermal shock: the earlier behaviour, "
                                  "kept for comparison; docs/tmc-sph.md)")
    thermal_rebuild_tolerance: float = Field(
        0.01, gt=0.0, description="coupled runs: rebuild the heat operator when particles moved this fraction of dx")
    max_speed_factor: float = Field(1.0, gt=0.0, description="instability watch: stop when |v| exceeds this times the sound speed")
    min_pair_distance: float = Field(0.2, gt=0.0, lt=1.0, description="instability watch: stop when two particles come closer than this times dx")
    quasi_static: QuasiStatic = Field(default_factory=QuasiStatic, description="time.mechanics quasi_static settings")


class Limits(StrictModel):
    """Cost guards, checked before anything is allocated (docs/reliability.md); raise one with
    ``--set limits.KEY=VALUE`` to run a bigger scene on purpose."""

    max_particles: PositiveFloat = Field(5e6, description="largest particle count (estimated from the boxes and dx)")
    max_steps: PositiveFloat = Field(1e8, description="largest number of time steps (time.end / dt)")
    max_particle_steps: PositiveFloat = Field(1e12, description="largest particles x steps (about 3 h at 1e8 particle-steps/s)")
    max_memory_bytes: PositiveFloat = Field(16e9, description="largest estimated memory [bytes]")
    max_output_bytes: PositiveFloat = Field(50e9, description="largest estimated output size [bytes] (particles.h5 + VTU)")


class SlabSeriesReference(StrictModel):
    kind: Literal["slab_series"] = "slab_series"
    axis: Literal["x", "y", "z"] = Field("x", description="axis along which T varies")
    origin: float = Field(0.0, description="coordinate of the first held face [m]")
    length: PositiveFloat = Field(description="distance between the held faces L [m]")
    initial_temperature: PositiveFloat
    boundary_temperature: PositiveFloat
    material: str = Field(description="material whose diffusivity k/(rho c) the series uses")


class Analysis(StrictModel):
    reference: Optional[SlabSeriesReference] = Field(None, description="analytical solution compared along the probes")
    plot_probes: list[str] = Field(default_factory=list, description="probes plotted vs the reference")
    plot_fields: list[SafeName] = Field(default_factory=lambda: ["temperature"],
                                   description="fields plotted along the probes")
    field_snapshots: bool = Field(True, description="coupled runs: PNG maps of |u| at every output time")


class Scene(StrictModel):
    name: SafeName = Field(description="scene name (used in output file names: letters, digits, _ . + -)")
    dimension: Literal[1, 2, 3]
    resolution: Resolution
    materials: dict[str, Material]
    bodies: list[Body] = Field(min_length=1)
    physics: list[Literal["thermal", "mechanical"]] = Field(
        default_factory=lambda: ["thermal"], description="which physics to solve: thermal, mechanical (coupled TMC-SPH)")
    velocity_boundaries: list[VelocityBoundary] = Field(default_factory=list)
    body_force: Optional[list[float]] = Field(None, description="body force per unit mass g [m/s^2]")
    temperature_boundaries: list[TemperatureBoundary] = Field(default_factory=list)
    surface_heat: list[SurfaceHeatBoundary] = Field(
        default_factory=list, description="heat flux, convection and radiation on regions' free faces (thermal)")
    heat_sources: list[HeatSource] = Field(default_factory=list)
    time: TimeControl
    probes: list[Probe] = Field(default_factory=list)
    numerics: Numerics = Field(default_factory=Numerics)
    analysis: Analysis = Field(default_factory=Analysis)
    output_vtu: bool = Field(True, description="write one .vtu per output time and a .pvd collection")
    limits: Limits = Field(default_factory=Limits, description="cost guards (refused above; see docs/reliability.md)")
    checkpoint_interval_s: Optional[float] = Field(
        60.0, ge=0.0, description="wall-clock seconds between checkpoints (checkpoint.h5; also at every output); "
                                  "null: none. A re-run into the same directory resumes from it")

    @model_validator(mode="after")
    def _consistency(self):
        d = self.dimension
        names = [b.name for b in self.bodies]
        check_unique_names(names, "body names")
        for b in self.bodies:
            if b.material not in self.materials:
                raise ValueError(f"body '{b.name}': material '{b.material}' is not in materials "
                                 f"(have: {', '.join(self.materials) or 'none'})")
            if b.box is not None and len(b.box.lower) != d:
                raise ValueError(f"body '{b.name}': box needs {d} coordinates for dimension {d}")
            if b.mesh is not None:
                m = b.mesh
                if m.translate is not None and len(m.translate) != d:
                    raise ValueError(f"body '{b.name}': mesh.translate needs {d} coordinates")
                if isinstance(m.scale, list) and len(m.scale) != d:
                    raise ValueError(f"body '{b.name}': mesh.scale needs one value or {d}")
                if m.rotate_deg is not None and len(m.rotate_deg) != (3 if d == 3 else 1):
                    raise ValueError(f"body '{b.name}': mesh.rotate_deg needs {3 if d == 3 else 1} angle(s) in {d}D")
                if d == 1:
                    raise ValueError(f"body '{b.name}': mesh bodies need dimension 2 or 3")
            for ic in b.initial_conditions:
                if ic.velocity is not None and len(ic.velocity) != d:
                    raise ValueError(f"body '{b.name}': initial_conditions velocity needs {d} components")
        for what, regions in (("surface_heat", [(x.name, x.region) for x in self.surface_heat]),
                              ("temperature boundary", [(x.name, x.region) for x in self.temperature_boundaries]),
                              ("velocity boundary", [(x.name, x.region) for x in self.velocity_boundaries]),
                              ("initial_conditions", [(b.name, ic.region) for b in self.bodies
                                                      for ic in b.initial_conditions])):
            for nm, r in regions:
                if (r.surface is not None or r.group is not None) and r.body in names and \
                        self.bodies[names.index(r.body)].mesh is None:
                    raise ValueError(f"{what} '{nm}': body '{r.body}' is a box; 'surface' and 'group' select from a "
                                     f"mesh body (use 'box' or 'side')")
                if r.box is not None and len(r.box.lower) != d:
                    raise ValueError(f"{what} '{nm}': box needs {d} coordinates")
                if r.body is not None and r.body not in names:
                    raise ValueError(f"{what} '{nm}': body '{r.body}' does not exist (have: {', '.join(names)})")
        for tb in self.temperature_boundaries:
            r = tb.region
            if r.box is not None and len(r.box.lower) != d:
                raise ValueError(f"boundary '{tb.name}': box needs {d} coordinates")
            if r.body is not None and r.body not in names:
                raise ValueError(f"boundary '{tb.name}': body '{r.body}' does not exist (have: {', '.join(names)})")
            if r.side is not None and "xyz".index(r.side[0]) >= d:
                raise ValueError(f"boundary '{tb.name}': side '{r.side}' does not exist in {d}D")
        for vb in self.velocity_boundaries:
            if len(vb.velocity) != d:
                raise ValueError(f"velocity boundary '{vb.name}': velocity needs {d} components (null = free)")
            if vb.region.body is not None and vb.region.body not in names:
                raise ValueError(f"velocity boundary '{vb.name}': body '{vb.region.body}' does not exist")
        if self.body_force is not None and len(self.body_force) != d:
            raise ValueError(f"body_force needs {d} components")
        mech_bodies = [b for b in self.bodies if "mechanical" in (b.physics or self.physics)]
        if mech_bodies and "mechanical" not in self.physics:
            raise ValueError("a body asks for mechanical physics but the scene's physics does not include it")
        if "thermal" not in self.physics:
            raise ValueError("physics [mechanical] alone (isothermal mechanics) is not supported: every scene carries "
                             "temperature and the thermoelastic coupling; use physics: [thermal, mechanical] (with "
                             "thermal_expansion: 0 for no coupling) or [thermal]")
        if "mechanical" in self.physics:
            ratio = self.resolution.support / self.resolution.dx
            if ratio < MECHANICS_MIN_H_OVER_DX:
                raise ValueError(f"h/dx = {ratio:.3g} is below {MECHANICS_MIN_H_OVER_DX:g}, the smallest support for "
                                 f"which the solid is validated (at h/dx 1.2 the P-wave front runs about 30% slow: "
                                 f"too few neighbours for the momentum sums); use h/dx in "
                                 f"[{MECHANICS_MIN_H_OVER_DX:g}, 4] (the paper uses 1.8)")
            if not mech_bodies:
                raise ValueError("physics includes mechanical but every body is thermal-only")
            if self.time.integrator == "implicit":
                raise ValueError("time.integrator implicit is for thermal-only scenes (particles static)")
            if self.time.mechanics == "quasi_static" and self.numerics.beta1 == 0 and self.numerics.beta2 == 0:
                raise ValueError("time.mechanics quasi_static needs the artificial viscosity (numerics.beta1 or "
                                 "beta2 > 0): it is the relaxation's control of the zero-energy modes (without it "
                                 "the relaxation does not converge); use time.mechanics: dynamic")
            timed = [tb.name for tb in self.temperature_boundaries if not isinstance(tb.temperature, (int, float))]
            if self.surface_heat or timed:
                raise ValueError("surface_heat and held-temperature tables are implemented for thermal-only scenes "
                                 "(physics: [thermal]); the coupled driver holds constant temperatures only "
                                 f"(got {', '.join([s.name for s in self.surface_heat] + timed)})")
        for b in self.bodies:
            if b.physics is not None and "thermal" not in b.physics and "thermal" in self.physics:
                raise ValueError(f"body '{b.name}': every body carries temperature; physics must include thermal")
            if b.initial_velocity is not None and len(b.initial_velocity) != d:
                raise ValueError(f"body '{b.name}': initial_velocity needs {d} components")
        for hs in self.heat_sources:
            if len(hs.position) != d:
                raise ValueError(f"heat source '{hs.name}': position needs {d} coordinates")
        for p in self.probes:
            for pt in (p.start, p.end, p.point):
                if pt is not None and len(pt) != d:
                    raise ValueError(f"probe '{p.name}': points need {d} coordinates")
        probe_names = {p.name for p in self.probes}
        for pn in self.analysis.plot_probes:
            if pn not in probe_names:
                raise ValueError(f"analysis.plot_probes: probe '{pn}' is not defined (have: {', '.join(sorted(probe_names)) or 'none'})")
        ref = self.analysis.reference
        if ref is not None and ref.material not in self.materials:
            raise ValueError(f"analysis.reference.material '{ref.material}' is not in materials")
        if self.time.integrator == "implicit" and self.time.dt != "auto" and self.time.dt > self.time.end:
            raise ValueError("time.dt exceeds time.end")
        return self
