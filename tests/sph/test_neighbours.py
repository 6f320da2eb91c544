"""Cell-list neighbour search against scipy's cKDTree (an independent implementation)."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from sphsolver.neighbours import build_neighbour_slots


@pytest.mark.parametrize("dim,n", [(1, 300), (2, 2000), (3, 3000)])
def test_matches_kdtree_on_random_points(dim, n):
    rng = np.random.default_rng(7 + dim)
    x = rng.random((n, dim)) * np.array([1.0, 0.5, 0.3][:dim])
    radius = 0.05 if dim < 3 else 0.08
    nbr, cnt = build_neighbour_slots(x, radius)
    tree = cKDTree(x)
    for i in range(n):
        ref = sorted(j for j in tree.query_ball_point(x[i], radius * (1 - 1e-12)) if j != i)
        got = nbr[i, :cnt[i]].tolist()
        assert got == ref, f"particle {i}"
        assert np.all(nbr[i, cnt[i]:] == i)  # padding points at the particle itself


def test_lattice_counts_paper_resolution():
    dx = 0.01
    X, Y = np.meshgrid(np.arange(21) * dx, np.arange(11) * dx, indexing="ij")
    x = np.c_[X.ravel(), Y.ravel()]
    _, cnt = build_neighbour_slots(x, 1.8 * dx)
    cnt = cnt.reshape(21, 11)
    assert cnt[5, 5] == 8 and cnt[0, 5] == 5 and cnt[0, 0] == 3


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_per_particle_radius_uses_the_pair_mean(dim):
    """Mixed resolutions: j is i's neighbour iff |x_ij| < (r_i + r_j)/2 (symmetric), checked
    by brute force on random points with radii spanning 4x."""
    rng = np.random.default_rng(3 + dim)
    n = {1: 200, 2: 800, 3: 800}[dim]
    x = rng.random((n, dim))
    r = rng.uniform(0.03, 0.12, n)
    nbr, cnt = build_neighbour_slots(x, r)
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    want = (d < 0.5 * (r[:, None] + r[None, :])) & ~np.eye(n, dtype=bool)
    for i in range(n):
        assert nbr[i, :cnt[i]].tolist() == np.flatnonzero(want[i]).tolist(), f"particle {i}"
    assert np.array_equal(want, want.T)


def test_a_particle_thrown_far_away_does_not_break_the_search():
    """A run going unstable can leave one particle at 1e12 m (finite): the cell count of that
    extent once wrapped the int64 product negative, passed the cell cap and indexed out of
    bounds (a segfault). Now the others' neighbours are unchanged and the far one has none."""
    rng = np.random.default_rng(3)
    x = rng.random((300, 2)) * 0.1
    nbr, cnt = build_neighbour_slots(x, 0.02)
    y = x.copy()
    y[5] = [1e12, -1e12]     # each axis 5e13 cells of 0.02 m: their product wraps int64
    nbr2, cnt2 = build_neighbour_slots(y, 0.02)
    assert cnt2[5] == 0
    for i in range(300):
        if i != 5:
            assert set(nbr2[i, :cnt2[i]]) == set(nbr[i, :cnt[i]]) - {5}


def test_non_finite_positions_are_refused_with_the_particle_named():
    x = np.random.default_rng(4).random((50, 3))
    x[17, 1] = np.nan
    with pytest.raises(ValueError, match="particle 17 is not finite"):
        build_neighbour_slots(x, 0.3)
