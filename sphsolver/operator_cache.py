"""A disk cache of the scene's static thermal operator and its forward-Euler stability limit.

Building the conservative operator (per-particle consistency solves) and the ARPACK
eigenvalue estimate of its stability limit cost seconds on a 25k-particle scene and are the
same for every run of the same particles: the cache keys them by a SHA-256 of everything the
operator is built from (positions, supports, held flags, k, rho, c, volumes, cell extents,
scheme, heat sources, the builder's source files) and stores plain arrays (``.npz``, no
pickle). **Opt-in**: only where ``$MDSPH_CACHE_DIR`` names a directory (``off`` or unset: no cache),
because a run writes nothing outside its ``--out`` unless asked to (docs/reliability.md). A
damaged or unreadable entry is rebuilt; a failed write only loses the cache.
"""
from __future__ import annotations

import hashlib
import os
from dataclasses import fields
from pathlib import Path

import numpy as np

SCALARS = ("laplacian", "correction_fallbacks", "source_power", "consistency_residual", "solver_iterations")
ARRAYS = ("nbr", "cnt", "a", "src", "fixed", "heat_capacity", "volume", "held_rows")


def cache_dir() -> Path | None:
    env = os.environ.get("MDSPH_CACHE_DIR")
    if env is None or env.lower() in ("off", "none", "0", ""):
        return None
    return Path(env) if env else None


def _code_digest() -> bytes:
    here = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for name in ("heat_operator.py", "thermal.py", "cells.py", "neighbours.py", "kernels/heat.py", "kernels/lucy.py"):
        p = here / name
        if p.exists():
            h.update(p.read_bytes())
    return h.digest()


def operator_key(ps, sources, laplacian: str) -> str:
    h = hashlib.sha256(_code_digest())
    for a in (ps.x, ps.h_p, ps.fixed, ps.k, ps.rho, ps.c, ps.vol, ps.cell_vol, ps.cell_ext):
        arr = np.ascontiguousarray(a)
        h.update(str(arr.dtype).encode() + str(arr.shape).encode())
        h.update(arr.tobytes())
    h.update(laplacian.encode())
    h.update(repr([(list(s.position), float(s.power)) for s in sources]).encode())
    return h.hexdigest()


#: the method recorded when the explicit stability limit was not needed (implicit integrators)
LIMIT_NOT_COMPUTED = "not computed (implicit integrator: no stability limit)"


def thermal_operator_with_limit(ps, sources, laplacian: str, *, need_limit: bool = True):
    """(ThermalOperator, stability limit [s], method) from the cache or built (then stored).
    The method gains ' (cached)' when read back. ``need_limit=False`` (implicit integration):
    a fresh build skips the eigenvalue estimate (0.4 s on the paper's plate) and returns
    (op, None, LIMIT_NOT_COMPUTED); nothing is stored then."""
    from .thermal import ThermalOperator, build_thermal_operator

    root = cache_dir()
    key = operator_key(ps, sources, laplacian) if root is not None else None
    path = root / f"{key}.npz" if root is not None else None
    if path is not None and path.exists():
        try:
            with np.load(path, allow_pickle=False) as z:
                kw = {k: z[k] for k in ARRAYS if k in z.files}
                kw["fixed"] = kw["fixed"].astype(bool)
                kw["laplacian"] = str(z["laplacian"])
                kw["correction_fallbacks"] = int(z["correction_fallbacks"])
                kw["source_power"] = float(z["source_power"])
                kw["consistency_residual"] = float(z["consistency_residual"])
                kw["solver_iterations"] = int(z["solver_iterations"])
                limit, method = float(z["limit"]), str(z["method"])
            known = {f.name for f in fields(ThermalOperator)}
            op = ThermalOperator(**{k: v for k, v in kw.items() if k in known})
            return op, limit, f"{method} (cached)"
        except Exception:  # damaged entry: rebuild
            pass
    op = build_thermal_operator(ps, sources, laplacian)
    if not need_limit:
        return op, None, LIMIT_NOT_COMPUTED
    limit, method = op.stability_limit()
    if path is not None:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
            data = {k: getattr(op, k) for k in ARRAYS if getattr(op, k) is not None}
            data.update({k: np.asarray(getattr(op, k)) for k in SCALARS})
            np.savez(tmp, limit=np.asarray(limit), method=np.asarray(method), **data)
            os.replace(tmp, path)
        except OSError:
            pass
    return op, limit, method
