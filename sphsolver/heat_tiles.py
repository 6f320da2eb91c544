"""Particle tiles for the explicit heat step of mid-size scenes (time blocking).

Below ``kernels.heat.PARALLEL_MIN_PARTICLES`` one forward-Euler step is too short for a
parallel region to pay for waking the second thread (docs/benchmarks.md), so the whole-array
step runs on one core. Tiles let both cores work: the particles are cut into slabs along
x (cores), each slab gets a halo of ``block`` neighbour hops, and each thread advances its own
copy ``block`` steps before the cores are written back: one parallel region per block. The
cores' temperatures are bitwise those of the whole-array step (an edge value of a halo is wrong
after a step, and that error moves one hop a step, so it never reaches the core within a
block); the redundant work is the halos'. A ``HeatTiles`` is built once per operator.
"""
from __future__ import annotations

import numpy as np

#: the default steps per block, and the smallest scene tiled (below it a block is microseconds)
BLOCK_STEPS = 10
MIN_PARTICLES = 2_000
#: tiles are not used when their halos would add more than this fraction of work
MAX_HALO_FRACTION = 0.35


class HeatTiles:
    """Two (``count``) x-slabs of the operator's particles with halos of ``block`` hops, as the
    padded arrays ``kernels.heat.explicit_heat_steps_tiled`` reads."""

    def __init__(self, x: np.ndarray, op, count: int = 2, block: int = BLOCK_STEPS):
        n, width = op.nbr.shape
        nbr = np.asarray(op.nbr)
        order = np.argsort(np.asarray(x)[:, 0], kind="stable")
        cores = [np.sort(c) for c in np.array_split(order, count)]
        held = np.asarray(op.held_rows if op.held_rows is not None else np.zeros((0, 2), np.int64))
        locs = []
        for c in cores:
            inside = np.zeros(n, dtype=bool)
            inside[c] = True
            reach = inside.copy()
            for _ in range(block):                       # one neighbour hop per step of a block
                grow = np.zeros(n, dtype=bool)
                grow[nbr[reach].ravel()] = True
                reach |= grow
            locs.append(np.concatenate([c, np.flatnonzero(reach & ~inside)]))
        self.count, self.block = count, block
        self.core_sizes = [c.size for c in cores]
        self.sizes = [loc.size for loc in locs]
        self.halo_fraction = (sum(self.sizes) - n) / max(n, 1)
        m = max(self.sizes)
        self.idx = np.zeros((count, m), np.int64)
        self.size = np.array(self.sizes, np.int64)
        self.core = np.array(self.core_sizes, np.int64)
        self.nbr = np.zeros((count, m, width), np.int32)
        self.a = np.zeros((count, m, width))
        self.src = np.zeros((count, m))
        nh = []
        for t, loc in enumerate(locs):
            g2l = np.full(n, -1, np.int64)
            g2l[loc] = np.arange(loc.size)
            local = g2l[nbr[loc]]
            cut = local < 0                                 # beyond the halo: held at the particle itself
            local[cut] = np.broadcast_to(np.arange(loc.size)[:, None], local.shape)[cut]
            self.idx[t, :loc.size] = loc
            self.nbr[t, :loc.size] = local
            self.a[t, :loc.size] = np.where(cut, 0.0, op.a[loc])
            self.src[t, :loc.size] = op.src[loc]
            h = held[np.isin(held[:, 0], cores[t])]             # the held-neighbour rows of this core
            nh.append((g2l[h[:, 0]], h[:, 1], op.heat_capacity[h[:, 0]]))
        hmax = max([rows.size for rows, _, _ in nh] + [1])
        self.held = np.zeros((count, hmax, 2), np.int64)
        self.held_n = np.array([rows.size for rows, _, _ in nh], np.int64)
        self.hc = np.zeros((count, hmax))
        for t, (rows, slots, cap) in enumerate(nh):
            self.held[t, :rows.size, 0] = rows
            self.held[t, :rows.size, 1] = slots
            self.hc[t, :rows.size] = cap
        self.buf = np.zeros((count, 2, m))
        self.power = np.zeros((count, block))

    def arrays(self) -> tuple:
        return (self.idx, self.size, self.core, self.nbr, self.a, self.src, self.held, self.held_n, self.hc,
                self.block, self.buf, self.power)


def heat_tiles_for(x: np.ndarray, op) -> HeatTiles | None:
    """The tiles of a mid-size thermal scene (MIN_PARTICLES <= n < PARALLEL_MIN_PARTICLES), or
    None where the whole-array step is used (small or large scenes, halos too large)."""
    from .kernels.heat import PARALLEL_MIN_PARTICLES

    n = op.nbr.shape[0]
    if not MIN_PARTICLES <= n < PARALLEL_MIN_PARTICLES:
        return None
    tiles = HeatTiles(x, op)
    return tiles if tiles.halo_fraction <= MAX_HALO_FRACTION else None
