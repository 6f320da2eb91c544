"""Continuum solvers of mdsph: SPH kernels, the thermal and thermo-mechanically coupled SPH
solvers (TMC-SPH), and reference solvers (analytical series, finite differences).

Layout: ``kernels/`` holds the numba-compiled physics over plain arrays; ``scene`` the
validated scene model; ``particles`` turns a scene into arrays; ``thermal`` drives the heat
solver and ``coupled`` the thermo-mechanical system; ``output`` writes H5MD/VTU/PVD and reads
particles.h5 back; ``analytical`` the closed-form references.
"""
from . import _numba_cache

_numba_cache.configure()     # one numba cache directory per version of the kernel sources (stale code never loads)
from . import _threads  # noqa: F401,E402  (sets a non-spinning threading layer before numba starts)
