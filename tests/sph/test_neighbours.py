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
