"""Checkpoints of running ``simulate`` jobs (HDF5, written atomically).

``checkpoint.h5`` in the output directory holds the complete integrator state (arrays) and
a JSON ``meta`` attribute (time, step counters, frames already written, the sha256 of the
resolved scene). A re-run into the same directory continues from it; results are bitwise
identical to an uninterrupted run because every quantity the integrator carries between
steps is stored (including neighbour lists and frozen pair coefficients).
"""
from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path

import h5py
import numpy as np

from mdsph.artefacts import SCHEMA_VERSIONS, atomic_path
from mdsph.errors import ArtefactError
from mdsph.safeio import ensure_room, safe_subpath

NAME = "checkpoint.h5"


def scene_digest(scene) -> str:
    return hashlib.sha256(scene.model_dump_json().encode()).hexdigest()


def arrays_digest(meta: dict, arrays: dict[str, np.ndarray]) -> str:
    """sha256 over the meta (without its digest) and every array's name, dtype, shape and bytes."""
    h = hashlib.sha256(json.dumps({k: v for k, v in meta.items() if k != "state_sha256"},
                                  sort_keys=True).encode())
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(f"{k}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save(out_dir: Path, meta: dict, arrays: dict[str, np.ndarray]) -> Path:
    path = safe_subpath(out_dir, NAME)
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    meta = {**meta, "state_sha256": arrays_digest(meta, arrays)}
    ensure_room(path, sum(a.nbytes for a in arrays.values()))
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["schema"] = "mdsph.checkpoint"
            f.attrs["schema_version"] = SCHEMA_VERSIONS["mdsph.checkpoint"]
            f.attrs["meta"] = json.dumps(meta)
            for k, v in arrays.items():
                f.create_dataset(k, data=np.asarray(v))
    return path


def load(out_dir: Path, digest: str) -> tuple[dict, dict[str, np.ndarray]] | None:
    """The checkpoint in ``out_dir`` (None if there is none). Refuses one made by another scene."""
    path = Path(out_dir) / NAME
    if path.is_symlink():
        raise ArtefactError(f"{path}: is a symbolic link; refusing to read it as a checkpoint")
    if not path.exists():
        return None
    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("schema") != "mdsph.checkpoint":
                raise ArtefactError(f"{path}: not an mdsph checkpoint")
            version = int(f.attrs.get("schema_version", 0))
            if version != SCHEMA_VERSIONS["mdsph.checkpoint"]:
                raise ArtefactError(f"{path}: checkpoint schema version {version} is not supported")
            meta = json.loads(f.attrs["meta"])
            arrays = {k: f[k][...] for k in f.keys()}
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise ArtefactError(f"{path}: checkpoint is unreadable ({exc}); remove it or use --force") from None
    if meta.get("state_sha256") != arrays_digest(meta, arrays):
        raise ArtefactError(f"{path}: checkpoint is corrupt or was modified (its state does not match the "
                            f"sha256 it was written with); remove it or pass --force to start over")
    if meta.get("scene_sha256") != digest:
        raise ArtefactError(f"{path}: checkpoint was made by a different scene config; rerun with the same "
                            f"config and --set values to resume, or pass --force to start over")
    return meta, arrays


def remove(out_dir: Path) -> None:
    (Path(out_dir) / NAME).unlink(missing_ok=True)


class Clock:
    """Decides when to write a checkpoint: every ``interval_s`` of wall time (0: every chance)."""

    def __init__(self, interval_s: float | None):
        self.interval = interval_s
        self.last = time.monotonic()

    def due(self) -> bool:
        if self.interval is None:
            return False
        now = time.monotonic()
        if now - self.last >= self.interval:
            self.last = now
            return True
        return False
