"""Lennard-Jones reference values used to test the (force-field agnostic) stage analysis.

* Static fcc lattice sums (T -> 0): energy, virial stress under a homogeneous strain, bulk
  modulus -- exact for the same truncation LAMMPS uses (``lj/cut``, no shift/tail), and, for a
  long cutoff, the published full-range values (Lennard-Jones & Ingham lattice sums
  A12 = 12.13188, A6 = 14.45392; r0 = 1.09017 sigma; B0 = 75 eps/sigma^3, Kittel).
* Second virial coefficient of the (truncated) LJ gas, for the NPT ideal-gas-limit check.
* Reduced-unit conversions.
All functions take and return reduced units (eps = sigma = m = kB = 1) unless stated.
"""
from __future__ import annotations

import itertools

import numpy as np

FCC_A12 = 12.13188   # sum_j (r0/r_j)^12 over fcc neighbours, r0 = nearest-neighbour distance
FCC_A6 = 14.45392
FCC_R0 = 1.09017      # equilibrium nearest-neighbour distance / sigma (full range)
FCC_B0 = 75.0         # full-range bulk modulus at T = 0, eps/sigma^3 (Kittel, rounded)


def fcc_vectors(a: float, rmax: float) -> np.ndarray:
    """All fcc lattice vectors (conventional cube edge ``a``) with 0 < |r| <= rmax."""
    n = int(np.ceil(rmax / a)) + 1
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    cells = np.array(list(itertools.product(range(-n, n + 1), repeat=3)), float)
    pts = (cells[:, None, :] + basis[None]).reshape(-1, 3) * a
    r = np.linalg.norm(pts, axis=1)
    return pts[(r > 1e-12) & (r <= rmax)]


def _phi(r):
    return 4.0 * (r ** -12 - r ** -6)


def _dphi(r):
    return 4.0 * (-12.0 * r ** -13 + 6.0 * r ** -7)


def lattice_energy(a: float, rc: float) -> float:
    """Energy per atom of the static fcc lattice, pairs with r < rc (no shift)."""
    v = fcc_vectors(a, rc)
    r = np.linalg.norm(v, axis=1)
    return 0.5 * float(np.sum(_phi(r[r < rc])))


def lattice_pressure_tensor(a: float, strain: tuple[float, float, float], rc: float) -> np.ndarray:
    """Virial pressure tensor (compression positive, LAMMPS sign) of the static fcc lattice of
    edge ``a`` after the homogeneous diagonal strain ``strain`` (engineering, per axis)."""
    f = 1.0 + np.asarray(strain, float)
    v = fcc_vectors(a, rc / np.min(f) * 1.0001) * f
    r = np.linalg.norm(v, axis=1)
    keep = r < rc
    v, r = v[keep], r[keep]
    omega = a ** 3 / 4.0 * float(np.prod(f))
    w = -_dphi(r) / r
    return 0.5 / omega * np.einsum("j,ja,jb->ab", w, v, v)


def lattice_bulk_modulus(a: float, rc: float, h: float = 1e-4) -> float:
    """K = -V dP/dV of the static lattice (central difference in the isotropic strain)."""
    e = (1 + h) ** (1 / 3) - 1
    pp = np.trace(lattice_pressure_tensor(a, (e, e, e), rc)) / 3
    e2 = (1 - h) ** (1 / 3) - 1
    pm = np.trace(lattice_pressure_tensor(a, (e2, e2, e2), rc)) / 3
    return -(pp - pm) / (2 * h)


def equilibrium_lattice_constant(rc: float) -> float:
    """Edge a that zeroes the static pressure for the truncated potential."""
    from scipy.optimize import brentq

    def p(a):
        return np.trace(lattice_pressure_tensor(a, (0, 0, 0), rc)) / 3

    return float(brentq(p, 1.40, 1.75))


def second_virial(T: float, rc: float) -> float:
    """B2(T) = -2 pi int_0^rc (exp(-phi/T) - 1) r^2 dr for the truncated potential (sigma^3)."""
    from scipy.integrate import quad

    def f(r):
        return (np.exp(-_phi(r) / T) - 1.0) * r * r

    val = quad(f, 0.3, 1.0, limit=200)[0] + quad(f, 1.0, rc, limit=200)[0] - 0.3 ** 3 / 3
    return float(-2 * np.pi * val)
