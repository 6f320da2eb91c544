"""Time-blocked explicit heat steps on particle tiles (sphsolver.heat_tiles): the
temperatures are bitwise those of the whole-array step (the tiles recompute the same rows in
the same order; a halo of one neighbour hop per step keeps the edge error out of the cores),
and the held-neighbour energy is the same sum in another order (round-off), so the energy
balance still closes. Mixed lattices, held faces, a heat source, 1D/2D/3D, block lengths that
do not divide the step count."""
import numpy as np
import pytest

from sphsolver.heat_tiles import HeatTiles, heat_tiles_for
from sphsolver.kernels.heat import explicit_heat_steps_ledger, explicit_heat_steps_tiled
from sphsolver.particles import build_particles
from sphsolver.thermal import build_thermal_operator

from test_conservation import _box_scene


def _operator(dim, n_side, sources=(), hold=True, bodies=None):
    dx = 0.01
    bounds = [{"name": "cold", "region": {"body": "b", "side": "xmin"}, "temperature": 250.0},
              {"name": "hot", "region": {"body": "b", "side": "xmax"}, "temperature": 420.0}] if hold else []
    scene, _ = _box_scene(dim, n_side, dx, sources=sources, boundaries=bounds, bodies=bodies)
    ps = build_particles(scene, None)
    op = build_thermal_operator(ps, scene.heat_sources, "conservative")
    T = ps.T_init.copy()
    T[~ps.fixed] += np.random.default_rng(dim).normal(0.0, 5.0, int((~ps.fixed).sum()))   # a rough start
    return ps, op, T


@pytest.mark.parametrize("dim,n_side", [(1, 3000), (2, 60), (3, 16)])
@pytest.mark.parametrize("nsteps", [1, 9, 10, 37])
def test_tiled_steps_are_bitwise_the_whole_array_steps(dim, n_side, nsteps):
    ps, op, T0 = _operator(dim, n_side)
    lim, _ = op.stability_limit()
    dt = 0.9 * lim
    tiles = HeatTiles(ps.x, op, count=2, block=10)
    T_ref, T_til = T0.copy(), T0.copy()
    e_ref = explicit_heat_steps_ledger(T_ref, np.empty_like(T_ref), op.nbr, op.cnt, op.a, op.src, dt, nsteps,
                                       op.heat_capacity, op.held_rows)
    e_til = explicit_heat_steps_tiled(T_til, np.empty_like(T_til), tiles.arrays(), dt, nsteps)
    assert np.array_equal(T_til, T_ref)
    assert abs(e_til - e_ref) <= 1e-12 * max(abs(e_ref), 1e-30)
    assert abs(e_ref) > 0.0                        # the held faces did exchange heat


def test_tiles_with_a_source_and_three_tiles_keep_the_energy_balance():
    """A source in one tile's core, three tiles, blocks of 7: bitwise T, and the thermal energy
    change equals the held-neighbour energy plus the source energy to round-off."""
    ps, op, T0 = _operator(2, 50, sources=[{"name": "s", "position": [0.24, 0.25], "power": 40.0}])
    lim, _ = op.stability_limit()
    dt, nsteps = 0.5 * lim, 100
    tiles = HeatTiles(ps.x, op, count=3, block=7)
    T_ref, T_til = T0.copy(), T0.copy()
    explicit_heat_steps_ledger(T_ref, np.empty_like(T_ref), op.nbr, op.cnt, op.a, op.src, dt, nsteps,
                               op.heat_capacity, op.held_rows)
    e_held = explicit_heat_steps_tiled(T_til, np.empty_like(T_til), tiles.arrays(), dt, nsteps)
    assert np.array_equal(T_til, T_ref)
    gained = op.thermal_energy(T_til) - op.thermal_energy(T0)
    expected = e_held + op.source_power * dt * nsteps
    assert op.source_power > 0
    assert abs(gained - expected) <= 1e-9 * (abs(e_held) + op.source_power * dt * nsteps)


def test_which_scenes_are_tiled():
    """Small scenes (a block is microseconds) and scenes at or above the parallel threshold keep
    the whole-array step; the paper-size plate is tiled with halos of about 10 %."""
    ps, op, _ = _operator(2, 20)
    assert heat_tiles_for(ps.x, op) is None              # 400 particles
    ps, op, _ = _operator(2, 100)
    tiles = heat_tiles_for(ps.x, op)
    assert tiles is not None and tiles.halo_fraction < 0.35
    assert sum(tiles.core_sizes) == ps.n


def test_a_halo_shorter_than_the_block_is_seen():
    """The check above can fail: run blocks of 14 steps on halos of 10 hops and the cut-edge
    error reaches the cores."""
    ps, op, T0 = _operator(2, 60)
    lim, _ = op.stability_limit()
    tiles = HeatTiles(ps.x, op, count=2, block=10)
    tiles.block, tiles.power = 14, np.zeros((2, 14))
    T_ref, T_til = T0.copy(), T0.copy()
    explicit_heat_steps_ledger(T_ref, np.empty_like(T_ref), op.nbr, op.cnt, op.a, op.src, 0.9 * lim, 14,
                               op.heat_capacity, op.held_rows)
    explicit_heat_steps_tiled(T_til, np.empty_like(T_til), tiles.arrays(), 0.9 * lim, 14)
    assert not np.array_equal(T_til, T_ref)
