"""Balances the heat operator must keep, on scenes that are not the paper's.

- Energy: in an adiabatic body with sources, d/dt sum_i m_i c_i T_i = sum of source powers
  (to round-off, relative 1e-9), wherever the source sits (centre, face, corner) and in 1D, 2D
  and 3D; with held particles the change equals the power that entered through them.
- Flux continuity and the series-resistance interface temperature in steady layered bars,
  uniform and mixed spacing, 2D and 3D.
- Cell volumes tile the bodies (sum V = the bodies' measure).

The masses are the ones the operator balances (particle cells: half at faces, quarter at
edges, ...), which the run writes to particles.h5 as ``thermal_mass``.
"""
from __future__ import annotations

import numpy as np
import pytest

from sphsolver.cells import cell_extents, cell_volumes, free_surface_moments
from sphsolver.kernels.heat import explicit_heat_steps
from sphsolver.particles import build_particles
from sphsolver.scene import Scene
from sphsolver.thermal import build_thermal_operator


def _box_scene(dim, n_side, dx, sources=(), boundaries=(), laplacian="conservative", bodies=None, h_over_dx=1.8,
               materials=None):
    L = dx * (n_side - 1)
    up = [L] * dim
    if dim == 3:
        up = [L, 0.8 * L, 0.6 * L]
    doc = {
        "name": "box", "dimension": dim, "resolution": {"dx": dx, "h_over_dx": h_over_dx},
        "materials": materials or {"m": {"density": 1000.0, "specific_heat": 500.0, "conductivity": 2.0}},
        "bodies": bodies or [{"name": "b", "material": "m", "box": {"lower": [0.0] * dim, "upper": up},
                              "initial_temperature": 300.0}],
        "temperature_boundaries": list(boundaries),
        "heat_sources": list(sources),
        "time": {"end": 1.0, "outputs": []},
        "numerics": {"laplacian": laplacian},
    }
    return Scene.model_validate(doc), up


def _energy_drift(scene, n_steps=400):
    ps = build_particles(scene, None)
    op = build_thermal_operator(ps, scene.heat_sources, scene.numerics.laplacian)
    lim, _ = op.stability_limit()
    dt = 0.5 * lim
    T = ps.T_init.copy()
    e0 = op.thermal_energy(T)
    work = np.empty_like(T)
    explicit_heat_steps(T, work, op.nbr, op.cnt, op.a, op.src, dt, n_steps)
    gained = op.thermal_energy(T) - e0
    expected = op.source_power * dt * n_steps
    return gained, expected, ps, op, T


POSITIONS = {"centre": 0.5, "face": None, "corner": 0.0}


@pytest.mark.parametrize("dim,n_side", [(1, 41), (2, 21), (3, 9)])
@pytest.mark.parametrize("where", ["centre", "face", "corner"])
def test_source_energy_balance_adiabatic(dim, n_side, where):
    dx = 0.01
    L = dx * (n_side - 1)
    up = [L] * dim if dim < 3 else [L, 0.8 * L, 0.6 * L]
    if where == "centre":
        pos = [0.5 * u for u in up]
    elif where == "face":
        pos = [0.5 * u for u in up]
        pos[-1] = up[-1]          # on the upper face of the last axis (the end in 1D)
    else:
        pos = [0.0] * dim
    scene, _ = _box_scene(dim, n_side, dx, sources=[{"name": "s", "position": pos, "power": 50.0}])
    gained, expected, ps, op, T = _energy_drift(scene)
    # heat must have reached the faces for the check to mean anything
    assert T.max() - T.min() > 1e-3
    assert abs(gained - expected) <= 1e-9 * abs(expected), (gained, expected)


@pytest.mark.parametrize("laplacian", ["corrected"])
def test_old_corrected_scheme_is_not_conservative(laplacian):
    """The check above can fail: the per-particle correction loses energy at free faces."""
    scene, up = _box_scene(2, 21, 0.01, sources=[{"name": "s", "position": [0.1, 0.2], "power": 50.0}],
                           laplacian=laplacian)
    gained, expected, *_ = _energy_drift(scene)
    assert abs(gained - expected) > 1e-4 * abs(expected)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_energy_through_held_particles(dim):
    """With a held face, E(t) - E(0) = integral of the boundary power (forward Euler: exactly
    the sum of dt x power at each old state) plus the sources."""
    n_side = {1: 41, 2: 17, 3: 9}[dim]
    dx = 0.01
    L = dx * (n_side - 1)
    scene, up = _box_scene(dim, n_side, dx, sources=[{"name": "s", "position": [0.3 * L] * dim, "power": 20.0}],
                           boundaries=[{"name": "cold", "region": {"body": "b", "side": "xmax"}, "temperature": 250.0}])
    ps = build_particles(scene, None)
    op = build_thermal_operator(ps, scene.heat_sources, "conservative")
    dt = 0.5 * op.stability_limit()[0]
    T = ps.T_init.copy()
    work = np.empty_like(T)
    e0 = op.thermal_energy(T)
    e_b = 0.0
    n = 300
    for _ in range(n):
        e_b += dt * op.boundary_power(T)
        explicit_heat_steps(T, work, op.nbr, op.cnt, op.a, op.src, dt, 1)
    e_s = op.source_power * dt * n
    assert e_b < -1e-3 * e_s  # the cold face took a measurable amount of heat out
    assert abs(op.thermal_energy(T) - e0 - (e_b + e_s)) <= 1e-9 * (abs(e_b) + abs(e_s))


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_cells_tile_boxes(dim):
    dx = 0.01
    for n_side in (5, 8):
        up = [dx * (n_side - 1 - k) for k in range(dim)]
        axes = [np.arange(0.0, u + 1e-9, dx) for u in up]
        x = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
        ext = cell_extents(x, np.full(len(x), dx))
        V = cell_volumes(ext)
        assert V.sum() == pytest.approx(np.prod(up), rel=1e-12)
        a, B = free_surface_moments(ext)
        # closed surface: the area vectors sum to zero; each axis' faces sum to the cross-section
        assert np.allclose(a.sum(axis=0), 0.0, atol=1e-12)
        for d in range(dim):
            cross = np.prod([u for k, u in enumerate(up) if k != d]) if dim > 1 else 1.0
            assert a[a[:, d] > 0, d].sum() == pytest.approx(cross, rel=1e-12)


def test_cells_tile_mixed_spacing_bodies():
    """A coarse body meeting a 4x finer one face to face (as the insulated plate): the cells tile
    the union of the boxes."""
    scene = Scene.model_validate({
        "name": "two", "dimension": 2, "resolution": {"dx": 0.004, "h_over_dx": 1.8},
        "physics": ["thermal"],
        "materials": {"m": {"density": 1000.0, "specific_heat": 500.0, "conductivity": 2.0}},
        "bodies": [
            {"name": "fine", "material": "m", "box": {"lower": [0.0, 0.0], "upper": [0.02, 0.04]},
             "exclude_upper": [True, False], "dx": 0.001, "initial_temperature": 300.0, "physics": ["thermal"]},
            {"name": "coarse", "material": "m", "box": {"lower": [0.02, 0.0], "upper": [0.06, 0.04]},
             "initial_temperature": 300.0}],
        "time": {"end": 1.0, "outputs": []}})
    ps = build_particles(scene, None)
    assert ps.cell_vol.sum() == pytest.approx(0.06 * 0.04, rel=1e-12)


def _steady_layered(dim, mixed, k_ratio=100.0):
    """Bar along x: material A (k_a) on [0, La), B (k_b) on [La, L]; ends held; lateral faces free."""
    dxc = 0.004
    # the shipped insulated plate uses 4:1; in 3D 2:1 keeps the test small
    dxf = (dxc / 4 if dim == 2 else dxc / 2) if mixed else dxc
    La, L = 0.04, 0.12
    W = [0.024] * (dim - 1) if dim == 3 else [0.032] * (dim - 1)
    lower, mid, upper = [0.0] + [0.0] * (dim - 1), [La] + [0.0] * (dim - 1), [L] + W
    if dim == 3:
        W = [0.012, 0.012]
        upper = [L] + W
    bodies = [
        {"name": "a", "material": "a", "box": {"lower": lower, "upper": [La] + upper[1:]},
         "exclude_upper": [True] + [False] * (dim - 1), "initial_temperature": 350.0,
         **({"dx": dxf, "physics": ["thermal"]} if mixed else {})},
        {"name": "b", "material": "b", "box": {"lower": mid, "upper": upper}, "initial_temperature": 350.0}]
    doc = {"name": "layered", "dimension": dim, "resolution": {"dx": dxc, "h_over_dx": 1.8},
           "physics": ["thermal"],
           "materials": {"a": {"density": 1000.0, "specific_heat": 500.0, "conductivity": 1.0},
                         "b": {"density": 1000.0, "specific_heat": 500.0, "conductivity": k_ratio}},
           "bodies": bodies,
           "temperature_boundaries": [{"name": "hot", "region": {"body": "a", "side": "xmin"}, "temperature": 400.0},
                                      {"name": "cold", "region": {"body": "b", "side": "xmax"}, "temperature": 300.0}],
           "time": {"end": 1.0, "outputs": []}}
    scene = Scene.model_validate(doc)
    ps = build_particles(scene, None)
    op = build_thermal_operator(ps, [], "conservative")
    # steady state: A T = 0 on free rows with held values as Dirichlet data
    import scipy.sparse.linalg as spla
    A = op.matrix()
    free = ~ps.fixed
    T = ps.T_init.copy()
    rhs = -(A[free][:, ~free] @ T[~free])
    T[free] = spla.spsolve(A[free][:, free].tocsc(), rhs)
    return ps, op, T, La, L


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("mixed", [False, True])
def test_steady_layered_bar_flux_and_interface(dim, mixed):
    ps, op, T, La, L = _steady_layered(dim, mixed)
    # flux across planes x = const (sum of pair flows crossing the plane), per unit cross-section
    nbr, cnt, a, C = op.nbr, op.cnt, op.a, op.heat_capacity
    x = ps.x[:, 0]
    fluxes = []
    for xc in (0.3 * La + 0.0013, 0.8 * La + 0.0013, La + 0.2 * (L - La) + 0.0013, La + 0.7 * (L - La) + 0.0013):
        f = 0.0
        for i in range(ps.n):
            if x[i] >= xc or ps.fixed[i]:
                continue
            for k in range(cnt[i]):
                j = nbr[i, k]
                if x[j] > xc:
                    f -= C[i] * a[i, k] * (T[j] - T[i])   # flow from i (left) to j (right)
        fluxes.append(f)
    fluxes = np.array(fluxes)
    assert np.all(fluxes > 0)
    assert np.ptp(fluxes) <= 0.005 * fluxes.mean(), fluxes
    # series resistance: the interface temperature of the continuum problem. The materials meet
    # where the particle cells meet: half of A's spacing before B's box (A's upper face is excluded)
    ka, kb = 1.0, 100.0
    x_int = La - 0.5 * ps.dx_p[ps.body_id == 0].min()
    q = (400.0 - 300.0) / (x_int / ka + (L - x_int) / kb)
    T_int = 400.0 - q * x_int / ka
    # measured: linear fit of B's free particles extrapolated to the interface
    inb = (ps.body_id == 1) & ~ps.fixed
    p = np.polyfit(x[inb], T[inb], 1)
    assert abs(np.polyval(p, x_int) - T_int) <= 0.01 * 100.0, (np.polyval(p, x_int), T_int)
    # and the flux equals the series-resistance flux per unit cross-section
    area = np.prod(ps.x[:, 1:].max(axis=0) - ps.x[:, 1:].min(axis=0)) if dim > 1 else 1.0
    assert fluxes.mean() / area == pytest.approx(q, rel=0.01)


def test_source_reaching_no_free_particle_is_refused():
    """A source inside a held region would deliver nothing: one clear message, not a silent 0 W."""
    from mdsph.errors import ConfigError

    scene, up = _box_scene(2, 11, 0.01, sources=[{"name": "s", "position": [0.0, 0.05], "power": 5.0}],
                           boundaries=[{"name": "held", "region": {"body": "b", "side": "xmin", "layers": 3},
                                        "temperature": 300.0}])
    ps = build_particles(scene, None)
    with pytest.raises(ConfigError, match="heat_sources.0.position.*reaches no free particle"):
        build_thermal_operator(ps, scene.heat_sources, "conservative")
