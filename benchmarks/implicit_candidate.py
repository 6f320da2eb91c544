"""Cost of the implicit candidate for quasi-static mechanics (docs/speed-accuracy.md): one
sparse LU factorisation and solve of a tangent with the SPH stiffness sparsity on the
insulated plate's aluminium lattice (181 x 51 particles, 2 dof each; the collocated SPH
stiffness B D G couples particles within 2h = 3.6 dx). Values: a graph Laplacian + shift
(SPD, the sparsity and fill-in are what cost). Median of 3 after a warm-up.

    .venv/bin/python benchmarks/implicit_candidate.py [--nx 181 --ny 51]
"""
import argparse
import statistics
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.spatial import cKDTree


def tangent(nx, ny, reach=3.6):
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij"), -1).reshape(-1, 2).astype(float)
    pairs = cKDTree(g).query_pairs(reach, output_type="ndarray")
    n = g.shape[0]
    w = np.exp(-np.linalg.norm(g[pairs[:, 0]] - g[pairs[:, 1]], axis=1))
    rows, cols, vals = [], [], []
    for a in range(2):
        for b in range(2):
            rows += [2 * pairs[:, 0] + a, 2 * pairs[:, 1] + a]
            cols += [2 * pairs[:, 1] + b, 2 * pairs[:, 0] + b]
            vals += [-w * (1.0 if a == b else 0.3)] * 2
    A = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(2 * n, 2 * n))
    A = A + sp.diags(np.asarray(abs(A).sum(axis=1)).ravel() + 1e-3)
    return A.tocsc()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--nx", type=int, default=181)
    ap.add_argument("--ny", type=int, default=51)
    a = ap.parse_args()
    A = tangent(a.nx, a.ny)
    b = np.ones(A.shape[0])
    times = []
    for _ in range(4):
        t0 = time.perf_counter()
        lu = spla.splu(A)
        lu.solve(b)
        times.append(time.perf_counter() - t0)
    print(f"dof {A.shape[0]}, nnz {A.nnz}, LU fill {lu.L.nnz + lu.U.nnz}, factor+solve median "
          f"{statistics.median(times[1:]):.3f} s")


if __name__ == "__main__":
    main()
