"""The conduction operator: consistency, interfaces, sources, conservation."""
import numpy as np
import pytest
import scipy.sparse.linalg as spla

from sphsolver.kernels.heat import (assemble_conduction_coefficients, conduction_pair_factors,
                                    heat_conduction_rate, heat_source_rate, laplacian_correction)
from sphsolver.neighbours import build_neighbour_slots
from sphsolver.particles import build_particles
from sphsolver.scene import Scene
from sphsolver.thermal import build_thermal_operator


def lattice(nx, ny, dx):
    X, Y = np.meshgrid(np.arange(nx) * dx, np.arange(ny) * dx, indexing="ij")
    return np.c_[X.ravel(), Y.ravel()]


def laplacian_of(x, field, h, dim, corrected=True):
    n = x.shape[0]
    nbr, cnt = build_neighbour_slots(x, h)
    vol = np.full(n, (x[1, -1] - x[0, -1]) ** dim if dim > 1 else x[1, 0] - x[0, 0])
    F = conduction_pair_factors(x, nbr, cnt, vol, np.full(x.shape[0], h), dim)
    corr = laplacian_correction(x, nbr, cnt, F, dim)[0] if corrected else np.ones_like(F)
    one = np.ones(n)
    a = assemble_conduction_coefficients(F, corr, nbr, cnt, one, one, one, np.zeros(n, bool))
    return heat_conduction_rate(field, nbr, cnt, a, np.empty(n))


@pytest.mark.parametrize("h_over_dx", [1.2, 1.8, 2.5])
def test_corrected_laplacian_exact_for_quadratics_interior_and_edges(h_over_dx):
    dx = 0.01
    x = lattice(30, 20, dx)
    T = 3.0 * x[:, 0] ** 2 + 2.0 * x[:, 1] ** 2 + 5.0 * x[:, 0] * x[:, 1]   # lap = 10
    lap = laplacian_of(x, T, h_over_dx * dx, 2)
    reach = int(np.ceil(h_over_dx))
    inner = ((x[:, 0] > (reach - 0.5) * dx) & (x[:, 0] < (29 - reach + 0.5) * dx)
             & (x[:, 1] > (reach - 0.5) * dx) & (x[:, 1] < (19 - reach + 0.5) * dx))
    np.testing.assert_allclose(lap[inner], 10.0, rtol=1e-9)
    # along a free edge a field varying only along the edge diffuses at the interior rate
    Tx = x[:, 0] ** 2                                                       # lap = 2
    lapx = laplacian_of(x, Tx, h_over_dx * dx, 2)
    edge = (x[:, 1] < 0.5 * dx) & (x[:, 0] > (reach - 0.5) * dx) & (x[:, 0] < (29 - reach + 0.5) * dx)
    np.testing.assert_allclose(lapx[edge], 2.0, rtol=1e-9)


def test_plain_laplacian_shows_the_documented_biases():
    """The paper's plain sum at h/dx = 1.8 diffuses 1.053x the true rate in the interior and
    0.886x along a free edge (shared/notes/measured-facts.md, measured there on LAMMPS's
    implementation of the same sum)."""
    dx = 0.01
    x = lattice(30, 20, dx)
    lap = laplacian_of(x, x[:, 0] ** 2, 1.8 * dx, 2, corrected=False)
    interior = lap[(np.abs(x[:, 0] - 0.15) < 1e-9) & (np.abs(x[:, 1] - 0.1) < 1e-9)][0] / 2.0
    edge = lap[(np.abs(x[:, 0] - 0.15) < 1e-9) & (x[:, 1] < 1e-9)][0] / 2.0
    assert interior == pytest.approx(1.053, abs=0.001)
    assert edge == pytest.approx(0.886, abs=0.002)


def _bar_scene(k_left, k_right, n_left=20, n_right=30, dim=1, ny=5):
    dx = 0.01
    lower_r = n_left * dx
    def box(lo, hi):
        if dim == 1:
            return {"lower": [lo], "upper": [hi]}
        return {"lower": [lo, 0.0], "upper": [hi, (ny - 1) * dx]}
    return Scene.model_validate({
        "name": "bar", "dimension": dim, "resolution": {"dx": dx, "h_over_dx": 1.8},
        "materials": {"a": {"density": 1000.0, "specific_heat": 500.0, "conductivity": k_left},
                      "b": {"density": 2000.0, "specific_heat": 900.0, "conductivity": k_right}},
        "bodies": [{"name": "left", "material": "a", "box": box(0.0, (n_left - 1) * dx), "initial_temperature": 300.0},
                   {"name": "right", "material": "b", "box": box(lower_r, lower_r + (n_right - 1) * dx),
                    "initial_temperature": 300.0}],
        "temperature_boundaries": [
            {"name": "hot", "region": {"body": "left", "side": "xmin"}, "temperature": 500.0},
            {"name": "cold", "region": {"body": "right", "side": "xmax"}, "temperature": 50.0}],
        "time": {"end": 1.0},
    })


@pytest.mark.parametrize("k_left,k_right,dim", [(100.0, 10.0, 1), (0.32, 23800.5, 1), (0.32, 23800.5, 2),
                                                (237.0, 1.5, 2)])
def test_harmonic_interface_gives_series_resistance_steady_state(k_left, k_right, dim):
    """Steady state of a two-material bar: linear in each material, flux continuous and equal
    to dT / (L1/k1 + L2/k2), with the interface midway between the last particle of one
    material and the first of the other (the harmonic mean k_ij is exactly the series
    conductance of that bond)."""
    scene = _bar_scene(k_left, k_right, dim=dim)
    ps = build_particles(scene)
    op = build_thermal_operator(ps, [], "corrected")
    A = op.matrix().tocsc()
    free = ~ps.fixed
    rhs = -(A[free][:, ~ps.fixed == False] @ ps.T_init[ps.fixed])  # noqa: E712
    T = ps.T_init.copy()
    T[free] = spla.spsolve(A[free][:, free].tocsc(), rhs)
    dx = ps.dx
    x_int = (20 - 0.5) * dx
    L1, L2 = x_int - 0.0, (49 * dx) - x_int
    q = (500.0 - 50.0) / (L1 / k_left + L2 / k_right)
    xs = ps.x[:, 0]
    T_exact = np.where(xs < x_int, 500.0 - q * xs / k_left, 50.0 + q * (49 * dx - xs) / k_right)
    np.testing.assert_allclose(T, T_exact, rtol=1e-9, atol=1e-9 * 500)


def test_heat_source_delivers_exactly_its_power():
    """Adiabatic 2D body, one source: total heat sum m c T rises at exactly Q (zeta norm)."""
    scene = Scene.model_validate({
        "name": "src", "dimension": 2, "resolution": {"dx": 0.01, "h": 0.025},
        "materials": {"m": {"density": 2700.0, "specific_heat": 900.0, "conductivity": 200.0}},
        "bodies": [{"name": "b", "material": "m", "box": {"lower": [0, 0], "upper": [0.2, 0.1]},
                    "initial_temperature": 300.0}],
        "heat_sources": [{"name": "s", "position": [0.0731, 0.0457], "power": 1234.0}],
        "time": {"end": 1.0},
    })
    ps = build_particles(scene)
    op = build_thermal_operator(ps, scene.heat_sources, "paper")
    mass = ps.rho * ps.vol
    rate = heat_conduction_rate(ps.T_init + np.sin(ps.x[:, 0] * 40), op.nbr, op.cnt, op.a, np.empty(ps.n))
    # conduction (plain, symmetric) conserves energy exactly; the source adds Q
    assert abs(np.sum(mass * ps.c * rate)) < 1e-9 * np.sum(mass * ps.c * np.abs(rate))
    assert np.sum(mass * ps.c * op.src) == pytest.approx(1234.0, rel=1e-12)
    src, zeta = heat_source_rate(ps.x, ps.vol, ps.rho, ps.c, ps.fixed, np.array([[0.0731, 0.0457]]),
                                 np.array([1.0]), ps.h_p, 2)
    assert zeta[0] > 0
    # a source whose kernel only reaches held particles delivers nothing: zeta flags it
    held = np.ones(ps.n, dtype=bool)
    _, zeta0 = heat_source_rate(ps.x, ps.vol, ps.rho, ps.c, held, np.array([[0.0731, 0.0457]]),
                                np.array([1.0]), ps.h_p, 2)
    assert zeta0[0] == 0.0


def _thin_box_3d(dx):
    """benchmarks/scenes/box3d_thin.yaml: aluminium-like box 20 x 20 x 6 mm, held bottom face."""
    doc = {"name": "box3d", "dimension": 3, "resolution": {"dx": dx, "h_over_dx": 1.8}, "physics": ["thermal"],
           "materials": {"al": {"density": 2700.0, "specific_heat": 900.0, "conductivity": 237.0}},
           "bodies": [{"name": "plate", "material": "al", "box": {"lower": [0, 0, 0], "upper": [0.02, 0.02, 0.006]},
                       "initial_temperature": 293.0}],
           "temperature_boundaries": [{"name": "hot", "region": {"body": "plate", "side": "zmin"},
                                       "temperature": 400.0}],
           "time": {"end": 0.01, "outputs": []}}
    return build_particles(Scene.model_validate(doc), None)


def test_thin_3d_box_meets_the_consistency_tolerance_with_positive_symmetric_weights():
    """Issue 12: the edges and corners of a thin 3D box need weights the least-change (proximal)
    solve drove negative (it clipped 24 and stopped at 3.0e-2 at dx 2 mm); the entropic passes
    meet the conditions with positive weights, within a bounded CG work count."""
    from sphsolver.heat_operator import consistent_weights
    from sphsolver.simulate import CONSISTENCY_TOLERANCE
    ps = _thin_box_3d(0.002)
    x = np.ascontiguousarray(ps.x)
    nbr, cnt = build_neighbour_slots(x, ps.h_p)
    w, resid, iters, clipped = consistent_weights(x, nbr, cnt, ps.cell_vol, ps.cell_ext, ps.h_p, ps.fixed, 3)
    assert resid < 0.2 * CONSISTENCY_TOLERANCE, resid          # measured 7.4e-4
    assert clipped == 0
    real = (np.arange(nbr.shape[1])[None, :] < cnt[:, None]) & (nbr != np.arange(ps.n)[:, None])
    assert np.all(w[real] > 0.0)
    # symmetric: omega_ij = omega_ji
    i, k = np.nonzero(real)
    j = nbr[i, k]
    lookup = {(int(a), int(b)): w[a, kk] for a, kk, b in zip(i, k, j)}
    assert max(abs(lookup[(int(a), int(b))] - lookup[(int(b), int(a))]) for a, b in zip(i, j)) <= 1e-12 * w[real].max()
    # work bound: CG iterations (each one matrix-free operator application); measured 1870
    assert iters <= 3000, iters
    op = build_thermal_operator(ps, [], "conservative")
    assert op.consistency_residual < CONSISTENCY_TOLERANCE


def _operator_of(config, sets):
    from conftest import CONFIGS
    from mdsph.config import load_config

    if config == "box3d":
        ps = _thin_box_3d(0.002)
        return build_thermal_operator(ps, [], "conservative")
    path = CONFIGS / "sph" / config
    sc, _ = load_config(path, Scene, sets)
    ps = build_particles(sc, str(path))
    return build_thermal_operator(ps, sc.heat_sources, sc.numerics.laplacian)


@pytest.mark.parametrize("config,sets", [
    ("plate2d_heat.yaml", ["resolution.dx=0.02", "resolution.h=0.036"]),   # uniform 2D lattice, held faces
    ("rod1d_heat.yaml", []),                                                # 1D
    ("aluminium_polyimide_plate.yaml", ["resolution.dx=0.01", "bodies.0.dx=0.0025"]),  # 4:1 mixed lattice
    ("box3d", []),                                                          # thin 3D box, held face
])
def test_lanczos_stability_limit_matches_arpack_and_errs_on_the_safe_side(config, sets):
    """The forward-Euler limit 2/|lambda_max| of the conservative operator from Lanczos in the
    heat-capacity inner product (no scipy on the explicit path) against ARPACK at tolerance
    1e-10 on the assembled free-row matrix: |lambda| within 2e-4 (the residual tolerance
    1e-4 plus its bound; measured 2e-5 to 9e-5) and never below ARPACK's (the returned value
    is theta + residual: the limit errs small, i.e. safe)."""
    from sphsolver.thermal import lanczos_largest_magnitude

    op = _operator_of(config, sets)
    free = ~op.fixed
    assert op.capacity_symmetric()
    lz = lanczos_largest_magnitude(op, free)
    Af = op.matrix()[free][:, free]
    v0 = np.random.default_rng(1).standard_normal(Af.shape[0])
    ref = float(np.abs(spla.eigs(Af, k=1, which="LM", return_eigenvectors=False, tol=1e-10, maxiter=100000,
                                 v0=v0)[0]))
    assert lz is not None
    assert ref * (1 - 1e-9) <= lz <= ref * (1 + 2e-4), (lz, ref)
    limit, method = op.stability_limit()
    assert method == "eigenvalue" and limit == pytest.approx(2.0 / lz, rel=1e-12)


def test_forward_euler_is_stable_just_below_the_lanczos_limit_and_unstable_just_above():
    """The estimate is tight: 0.999 x the limit keeps a random initial field bounded over 4,000
    steps (the maximum principle: |T| never grows), 1.01 x makes it grow by orders of magnitude
    (the top mode's amplification |1 - 2.02| per step)."""
    from sphsolver.kernels.heat import explicit_heat_steps

    op = _operator_of("plate2d_heat.yaml", ["resolution.dx=0.02", "resolution.h=0.036"])
    limit, _ = op.stability_limit()
    T0 = np.where(op.fixed, 0.0, np.random.default_rng(0).standard_normal(op.fixed.size))
    src = np.zeros_like(T0)
    below = explicit_heat_steps(T0.copy(), np.zeros_like(T0), op.nbr, op.cnt, op.a, src, 0.999 * limit, 4000)
    above = explicit_heat_steps(T0.copy(), np.zeros_like(T0), op.nbr, op.cnt, op.a, src, 1.01 * limit, 4000)
    assert np.abs(below).max() <= np.abs(T0).max()
    assert np.abs(above).max() > 1e3 * np.abs(T0).max()
