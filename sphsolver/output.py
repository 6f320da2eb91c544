"""Particle output: H5MD trajectory (h5py), one VTU per output time (meshio) and a ParaView
``.pvd`` collection.

H5MD layout (https://www.nongnu.org/h5md/, version 1.1; mdsph layout 2)::

    /h5md                       attrs version=[1,1]; author/, creator/; modules/units (version [1,0], SI)
    /particles/all/box          attrs dimension, boundary=["none", ...]; edges, offset [m]
    /particles/all/<field>/{step,time,value}   time-dependent: step = integration step,
                                time [s] (attr unit), value (frames, N[, dim]) with attr unit
    /particles/all/<static>     time-independent fields as plain datasets (attr unit):
                                initial_position, material_id, body_id, fixed_temperature, ...
    /observables/probes/<probe>/{indices,s,<field>/{step,time,value}}
    /observables/energy/<term>/{step,time,value}
    /parameters                 attrs: scene name, dx, h, ..., mdsph_layout = 2

Every element's ``value`` (or static dataset) carries a ``unit`` attribute (H5MD units
module, SI; "1" for dimensionless numbers, ids and flags); ``stress`` carries ``components``
(the order of its columns, VTK's: xx, yy, zz, xy, yz, xz).

During a run the trajectory is a journal of whole files (:class:`H5MDWriter`), merged into
``particles.h5`` under a temporary name and renamed into place, so a crash at any instant
never leaves a half-written ``particles.h5`` where a good one stood, nor a journal that a
resume cannot read.
"""
from __future__ import annotations

import contextlib
import os
import shutil
import zipfile
import zlib as _zlib
from pathlib import Path
from xml.sax.saxutils import quoteattr

import h5py
import meshio
import numpy as np

from mdsph import __version__
from mdsph.artefacts import atomic_path, atomic_write_text
from mdsph.safeio import ensure_room, ensure_subdir, safe_subpath


#: layout version of particles.h5 (bump with SCHEMA_VERSIONS["mdsph.simulate"])
LAYOUT_VERSION = 2

#: SI unit of each field by name (H5MD units module syntax); "1": dimensionless, ids, flags.
#: Extensive per-particle quantities are per unit depth in 2D (m^2, kg/m) and per unit area in 1D.
_UNITS = {"position": "m", "initial_position": "m", "displacement": "m", "velocity": "m s-1",
          "temperature": "K", "density": "kg m-3", "stress": "Pa", "von_mises_stress": "Pa",
          "principal_stress": "Pa", "constrained_thermal_stress": "Pa", "pressure": "Pa",
          "thermal_strain": "1", "equivalent_plastic_strain": "1", "plastic": "1", "material_id": "1",
          "body_id": "1", "fixed_temperature": "1", "mechanical": "1", "relative_residual": "1",
          "indices": "1", "s": "m"}
_EXTENSIVE = {"thermal_volume": {3: "m3", 2: "m2", 1: "m"}, "thermal_mass": {3: "kg", 2: "kg m-1", 1: "kg m-2"}}
_ENERGY = {3: "J", 2: "J m-1", 1: "J m-2"}


def field_unit(name: str, dim: int) -> str:
    """The unit string of field/observable ``name`` in a ``dim``-dimensional scene; KeyError
    for a name with no known unit (so nothing is written without one)."""
    if name in _UNITS:
        return _UNITS[name]
    if name in _EXTENSIVE:
        return _EXTENSIVE[name][dim]
    if name.endswith("_J") or name in ("kinetic", "strain"):
        return _ENERGY[dim]
    raise KeyError(f"no unit known for output field '{name}' (add it to sphsolver.output._UNITS)")


#: column order of the stored ``stress`` per dimension (VTK's symmetric-tensor order, truncated)
STRESS_COMPONENTS = {1: ["xx", "yy", "zz"], 2: ["xx", "yy", "zz", "xy"],
                     3: ["xx", "yy", "zz", "xy", "yz", "xz"]}
_TENSOR_INDEX = {"xx": (0, 0), "yy": (1, 1), "zz": (2, 2), "xy": (0, 1), "yz": (1, 2), "xz": (0, 2)}


def stress_pairs(dim: int) -> list[tuple[int, int]]:
    """(row, column) of each stored stress component of a ``dim``-dimensional scene."""
    return [_TENSOR_INDEX[c] for c in STRESS_COMPONENTS[dim]]


def unit_suffix(unit: str) -> str:
    """A field-name suffix for ``unit``: "K" -> "K", "m s-1" -> "m_per_s", "kg m-3" -> "kg_per_m3",
    "1" (dimensionless) -> ""."""
    import re

    if unit == "1":
        return ""
    pos, neg = [], []
    for tok in unit.split():
        m = re.fullmatch(r"([A-Za-z]+)(-?\d+)?", tok)
        base, e = m.group(1), int(m.group(2) or 1)
        (pos if e > 0 else neg).append(base + (str(abs(e)) if abs(e) != 1 else ""))
    return "_".join(pos) + ("_per_" + "_".join(neg) if neg else "")


def _str(s: str):
    return np.bytes_(s.encode())


class ResumeMismatch(Exception):
    """The trajectory journal does not hold the frames the checkpoint says were written."""


#: the journal's header file (layout, box, parameters, static fields; HDF5)
JOURNAL_HEAD = "head.h5"
_STEP, _TIME = "__step__", "__time__"
_SERIES, _STATIC = "series:", "static:"


def _frame_name(k: int) -> str:
    return f"frame-{k:06d}.npz"


class H5MDWriter:
    """The H5MD trajectory of a run, written as a *journal* and published as one file.

    An HDF5 file appended to in place is not crash-consistent: a process killed while HDF5
    rewrites a grown compressed chunk or a B-tree node can leave a file whose index points at
    reused space, whatever was flushed before (CI, 2026-12-22: SIGKILL, then "filter returned
    failure during read" on the resume). So nothing is appended in place. The journal
    ``.particles.h5.partial/`` holds ``head.h5`` (H5MD header, box, parameters, static fields;
    written once) and one file per output frame, ``frame-000003.npz`` (numpy's archive,
    uncompressed: every element's entry of that frame, the probes' and the observables'
    included), each written whole under a temporary name, fsynced and renamed: a frame file is
    absent or complete, and never changes. A checkpoint records how many frames it covers; a
    resume checks those (zip CRCs) and deletes the rest. On publish the journal is merged into
    ``particles.h5`` in one deterministic pass (groups in sorted name order, each dataset
    created once and filled frame by frame), so an interrupted and resumed run gives the
    uninterrupted run's bytes; the journal goes when the run's checkpoint goes.
    """

    def __init__(self, path: Path, dim: int, n: int, box_lo, box_hi, parameters: dict,
                 resume_frames: int | None = None, element_attrs: dict[str, dict] | None = None):
        self.path = Path(path)
        out = self.path.parent
        safe_subpath(out, self.path.name)
        self.journal = safe_subpath(out, f".{self.path.name}.partial")
        self.n = n
        self.dim = dim
        #: extra attributes of an element's value dataset (e.g. stress: components)
        self.element_attrs = element_attrs or {}
        self.frames = 0                        # committed frame files
        self._pending: dict[str, np.ndarray] | None = None   # the frame being written
        self._head_static: dict[str, np.ndarray] | None = None
        self._head_args: tuple | None = None
        self._bytes = 0                        # the journal's size (the published file is no larger)
        if resume_frames is not None and (self.journal.exists() or self.journal.is_symlink()):
            self._reopen(resume_frames)
            return
        if resume_frames:
            raise ResumeMismatch(f"{self.journal}: missing")
        self._discard()
        ensure_subdir(out, self.journal.name)
        self._head_args = (dim, box_lo, box_hi, parameters)   # written with the static fields

    # -------------------------------------------------------------- journal
    def _reopen(self, frames: int) -> None:
        """Keep the journal's first ``frames`` frames (the checkpoint's), delete the rest."""
        j = self.journal
        if j.is_symlink() or not j.is_dir():
            raise ResumeMismatch(f"{j}: not a trajectory journal (an earlier version's partial file?)")
        head = j / JOURNAL_HEAD
        missing = [p for p in [JOURNAL_HEAD] + [_frame_name(k) for k in range(frames)] if not (j / p).is_file()]
        if missing:
            raise ResumeMismatch(f"{j}: {', '.join(missing[:3])} missing")
        for k in range(frames):                # a committed frame is whole (fsynced before its rename);
            p = j / _frame_name(k)              # one the disk lost (power cut) is caught here
            try:
                with zipfile.ZipFile(p) as z:
                    bad = z.testzip()
            except (OSError, zipfile.BadZipFile) as exc:
                raise ResumeMismatch(f"{p}: unreadable ({exc})") from None
            if bad is not None:
                raise ResumeMismatch(f"{p}: {bad} fails its CRC")
        try:
            with h5py.File(head, "r") as f:
                if int(f["parameters"].attrs["mdsph_layout"]) != LAYOUT_VERSION:
                    raise ResumeMismatch(f"{head}: layout {int(f['parameters'].attrs['mdsph_layout'])}")
                part = f["particles/all"]
                self._head_static = {k: part[k][()] for k in part if isinstance(part[k], h5py.Dataset)}
        except (OSError, KeyError) as exc:
            raise ResumeMismatch(f"{head}: unreadable ({exc})") from None
        kept = {JOURNAL_HEAD, *(_frame_name(k) for k in range(frames))}
        for p in j.iterdir():                  # frames after the checkpoint, temporary files
            if p.name not in kept:
                p.unlink()
        self.frames = frames
        self._bytes = sum(p.stat().st_size for p in j.iterdir())

    def _discard(self) -> None:
        j = self.journal
        if j.is_symlink() or j.is_file():
            j.unlink()                         # a planted link (never followed), an old-layout partial file
        elif j.is_dir():
            shutil.rmtree(j)

    def _ensure_head(self, static: dict[str, np.ndarray] | None = None) -> None:
        """Write the journal's head (once; a resumed journal has it)."""
        if self._head_args is None:
            return
        with atomic_path(self.journal / JOURNAL_HEAD) as tmp, h5py.File(tmp, "w") as f:
            self._write_head(f, *self._head_args)
            part = f["particles/all"]
            for name, arr in (static or {}).items():
                part.create_dataset(name, data=np.asarray(arr)).attrs["unit"] = _str(field_unit(name, self.dim))
        self._head_args = None
        self._head_static = {k: np.asarray(v) for k, v in (static or {}).items()}
        self._bytes += os.path.getsize(self.journal / JOURNAL_HEAD)

    def _write_head(self, f, dim, box_lo, box_hi, parameters) -> None:
        h5 = f.create_group("h5md")
        h5.attrs["version"] = np.array([1, 1], dtype=np.int32)
        a = h5.create_group("author")
        a.attrs["name"] = "mdsph user"
        c = h5.create_group("creator")
        c.attrs["name"] = "mdsph"
        c.attrs["version"] = __version__
        units = h5.create_group("modules/units")
        units.attrs["version"] = np.array([1, 0], dtype=np.int32)
        units.attrs["system"] = _str("SI")
        part = f.create_group("particles/all")
        box = part.create_group("box")
        box.attrs["dimension"] = np.int32(dim)
        box.attrs["boundary"] = np.array(["none"] * dim, dtype="S8")
        box.create_dataset("edges", data=np.asarray(box_hi) - np.asarray(box_lo)).attrs["unit"] = _str("m")
        box.create_dataset("offset", data=np.asarray(box_lo)).attrs["unit"] = _str("m")
        par = f.create_group("parameters")
        for k, v in parameters.items():
            par.attrs[k] = v
        par.attrs["mdsph_layout"] = np.int32(LAYOUT_VERSION)

    def _frame(self, step: int, time: float) -> dict[str, np.ndarray]:
        """The frame being written (one step and time for all its entries)."""
        if self._pending is None:
            self._ensure_head()
            self._pending = {_STEP: np.int64(step), _TIME: np.float64(time)}
        elif int(self._pending[_STEP]) != step or float(self._pending[_TIME]) != time:
            raise RuntimeError(f"one frame written with two times ({float(self._pending[_TIME])!r}, {time!r} s)")
        return self._pending

    def commit(self) -> None:
        """Write the frame, fsync it and rename it into the journal (a no-op if nothing was
        written since the last commit)."""
        if self._pending is None:
            return
        frame, self._pending = self._pending, None
        need = sum(a.nbytes for a in frame.values()) + 4096
        final = self.journal / _frame_name(self.frames)
        ensure_room(self.path, need, self._bytes)    # the published file: the journal's size at most
        with atomic_path(final) as tmp, open(tmp, "wb") as fh:   # temporary name, fsync, rename
            np.savez(fh, **frame)
        self.frames += 1
        self._bytes += os.path.getsize(final)

    flush = commit

    # -------------------------------------------------------------- writing
    def write_static(self, fields: dict[str, np.ndarray]) -> None:
        """Time-independent fields as plain datasets under particles/all (written once, into
        the journal's head; on a resume they are there already and must be unchanged)."""
        if self._head_args is not None:
            self._ensure_head(fields)
            return
        for name, arr in fields.items():
            have = (self._head_static or {}).get(name)
            if have is None or not np.array_equal(have, np.asarray(arr)):
                raise ResumeMismatch(f"particles/all/{name}: differs from this run's")

    def write_series(self, path: str, step: int, time: float, value) -> None:
        """One value of the time series element ``path`` (e.g. observables/energy/kinetic) in
        the frame being written."""
        field_unit(path.rpartition("/")[2], self.dim)       # every element has a unit (KeyError)
        self._frame(step, time)[_SERIES + path] = np.asarray(value, dtype=float)

    def write_frame(self, step: int, time: float, fields: dict[str, np.ndarray]):
        frame = self._frame(step, time)
        for name, arr in fields.items():
            field_unit(name, self.dim)
            frame[f"{_SERIES}particles/all/{name}"] = np.asarray(arr)

    def write_probe(self, name: str, indices: np.ndarray, s: np.ndarray, step: int, time: float,
                    fields: dict[str, np.ndarray]):
        frame = self._frame(step, time)
        parent = f"observables/probes/{name}"
        frame[f"{_STATIC}{parent}/indices"] = np.asarray(indices)
        frame[f"{_STATIC}{parent}/s"] = np.asarray(s)
        for fname, arr in fields.items():
            field_unit(fname, self.dim)
            frame[f"{_SERIES}{parent}/{fname}"] = np.asarray(arr)[indices]

    def close(self, keep: bool = True, publish: bool = True, keep_journal: bool = False):
        """End the trajectory. ``publish``: commit the frame being written and merge the
        journal into the final file (the journal stays if ``keep_journal``: the run's
        checkpoint still refers to it); ``publish=False``: drop the uncommitted frame and keep
        the journal for a resume; ``keep=False``: delete the journal."""
        if not keep:
            self.discard_journal()
            return
        if not publish:
            self._pending = None
            return
        self.commit()
        self._ensure_head()
        ensure_room(self.path, self._bytes)
        with atomic_path(self.path) as tmp:
            merge_journal(self.journal / JOURNAL_HEAD, [self.journal / _frame_name(k) for k in range(self.frames)],
                          tmp, self.dim, self.element_attrs)
        if not keep_journal:
            self._discard()

    def discard_journal(self) -> None:
        """Delete the journal (after the run's checkpoint is gone)."""
        self._pending = None
        self._discard()


def merge_journal(head: Path, frames: list[Path], dst: Path, dim: int,
                  element_attrs: dict[str, dict] | None = None) -> None:
    """Write the H5MD file of a journal: ``head`` (HDF5) and the frame archives, in order.

    One deterministic pass: groups in sorted name order, attributes and datasets of the head
    copied, each time series created once (value: one gzip-1 chunk per frame for per-particle
    arrays; the H5MD layout in the module docstring) and filled frame by frame; a static entry
    of the frames (a probe's indices) from its first frame. Every frame must hold the same
    elements (the writers write the same ones at every output)."""
    element_attrs = element_attrs or {}
    steps, times, small, series, static = [], [], {}, None, {}
    for k, p in enumerate(frames):         # pass 1: the layout, and every small member
        with np.load(p) as z:
            keys = sorted(z.files)
            ser = [key[len(_SERIES):] for key in keys if key.startswith(_SERIES)]
            if series is None:
                series = {}
                for key in ser:
                    a = z[_SERIES + key]
                    series[key] = (a.shape, a.dtype)
            elif sorted(series) != ser:
                raise RuntimeError(f"{p}: holds other elements than {frames[0].name}")
            steps.append(int(z[_STEP]))
            times.append(float(z[_TIME]))
            for key in ser:
                if not series[key][0]:
                    small.setdefault(key, []).append(z[_SERIES + key][()])
            for key in keys:
                if key.startswith(_STATIC):
                    static.setdefault(key[len(_STATIC):], z[key])
    series = series or {}
    tree: dict = {}
    for path, leaf in [*((p, ("series", p)) for p in series), *((p, ("static", p)) for p in static)]:
        node = tree
        *parents, last = path.split("/")
        for part in parents:
            node = node.setdefault(part, {})
        node[last] = leaf
    values: dict[str, h5py.Dataset] = {}
    nf = len(frames)

    def attrs(a, b):
        for key in sorted(a.attrs.keys()):
            b.attrs[key] = a.attrs[key]

    def build(b, h, node):
        if h is not None:
            attrs(h, b)
        names = sorted(set(h.keys() if h is not None else ()) | set(node))
        for name in names:
            leaf = node.get(name)
            if isinstance(leaf, tuple):
                kind, path = leaf
                if kind == "static":
                    ds = b.create_dataset(name, data=static[path])
                    ds.attrs["unit"] = _str(field_unit(name, dim))
                    continue
                g = b.create_group(name)
                g.create_dataset("step", data=np.asarray(steps, dtype=np.int64), maxshape=(None,), chunks=True)
                g.create_dataset("time", data=np.asarray(times, dtype=np.float64), maxshape=(None,),
                                 chunks=True).attrs["unit"] = _str("s")
                shape, dtype = series[path]
                if shape:
                    v = g.create_dataset("value", shape=(nf, *shape), dtype=dtype, maxshape=(None, *shape),
                                         chunks=(1, *shape), compression="gzip", compression_opts=1)
                    values[path] = v
                else:
                    v = g.create_dataset("value", data=np.asarray(small[path], dtype=dtype), maxshape=(None,),
                                         chunks=True, compression="gzip", compression_opts=1)
                v.attrs["unit"] = _str(field_unit(name, dim))
                for key, a in element_attrs.get(name, {}).items():
                    v.attrs[key] = a
                continue
            obj = h[name] if h is not None and name in h else None
            if isinstance(obj, h5py.Dataset):
                ds = b.create_dataset(name, data=obj[()], dtype=obj.dtype)
                attrs(obj, ds)
            else:
                build(b.create_group(name), obj, leaf or {})

    with h5py.File(head, "r") as fh, h5py.File(dst, "w", track_order=False) as fb:
        build(fb, fh, tree)
        for k, p in enumerate(frames):     # pass 2: the per-particle arrays, one frame at a time
            with np.load(p) as z:
                for path in sorted(values):
                    values[path][k] = z[_SERIES + path]


class VTUSeries:
    """One ``.vtu`` per output time (vertex cells, point data) plus the ``.pvd`` index.

    Points are the particles' reference (initial) positions; a coupled run's ``displacement``
    moves them to the deformed shape (ParaView: Warp By Vector, scale 1, once). Field names end
    in their SI unit (``temperature_K``, ``velocity_m_per_s``; none for dimensionless ones).
    ``stress_Pa`` is the full symmetric tensor, 6 components in VTK's order XX, YY, ZZ, XY, YZ,
    XZ (named; the components a 1D/2D scene does not have are 0), so ParaView's tensor filters
    take it; ``principal_stress_Pa`` holds its eigenvalues (max, mid, min) beside
    ``von_mises_stress_Pa``.
    """

    def __init__(self, out_dir: Path, name: str, resume_times: list[float] | None = None):
        self.dir = ensure_subdir(out_dir, "vtu")
        self.name = name
        self.entries: list[tuple[float, str]] = []
        self.pvd = safe_subpath(out_dir, f"{name}.pvd")
        for k, t in enumerate(resume_times or []):
            self.entries.append((t, f"vtu/{name}_{k:04d}.vtu"))

    def write(self, index: int, time: float, x: np.ndarray, fields: dict[str, np.ndarray], dim: int | None = None):
        n, xdim = x.shape
        dim = dim or xdim
        pts = np.zeros((n, 3))
        pts[:, :xdim] = x
        point_data = {}
        names = {}
        for k, v in fields.items():
            v = np.asarray(v)
            unit = field_unit(k, dim)
            key = f"{k}_{unit_suffix(unit)}" if unit != "1" else k
            if k == "stress":
                full = np.zeros((n, 3, 3))
                for c, (a, b) in enumerate(stress_pairs(dim)):
                    full[:, a, b] = full[:, b, a] = v[:, c]
                point_data[key] = np.stack([full[:, a, b] for a, b in (_TENSOR_INDEX[c] for c in
                                                                       STRESS_COMPONENTS[3])], axis=1)
                names[key] = ["XX", "YY", "ZZ", "XY", "YZ", "XZ"]
                pkey = f"principal_stress_{unit_suffix(unit)}"
                point_data[pkey] = np.linalg.eigvalsh(full)[:, ::-1].copy()
                names[pkey] = ["max", "mid", "min"]
                continue
            if v.ndim == 2 and v.shape[1] < 3 and v.shape[1] == xdim:
                pad = np.zeros((n, 3))
                pad[:, :xdim] = v
                v = pad
                names[key] = ["X", "Y", "Z"]
            if v.dtype == bool:
                v = v.astype(np.int8)
            point_data[key] = v
        mesh = meshio.Mesh(pts, [("vertex", np.arange(n).reshape(-1, 1))], point_data=point_data)
        fname = f"{self.name}_{index:04d}.vtu"
        with atomic_path(safe_subpath(self.dir, fname)) as tmp, _fast_zlib():
            meshio.write(tmp, mesh, file_format="vtu")
            _name_components(tmp, names)
        self.entries.append((time, f"vtu/{fname}"))
        self._write_pvd()

    def _write_pvd(self):
        lines = ['<?xml version="1.0"?>',
                 '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
                 "  <Collection>"]
        for t, f in self.entries:
            lines.append(f'    <DataSet timestep="{t:.9g}" group="" part="0" file={quoteattr(f)}/>')
        lines += ["  </Collection>", "</VTKFile>", ""]
        atomic_write_text(self.pvd, "\n".join(lines))


class _Zlib1:
    """zlib at level 1 (meshio's VTU writer calls ``zlib.compress(block)``, level 6)."""
    compress = staticmethod(lambda data: _zlib.compress(data, 1))
    decompress = staticmethod(_zlib.decompress)


@contextlib.contextmanager
def _fast_zlib():
    """meshio's VTU writer with zlib level 1 instead of 6: 6 ms instead of 23 ms for a
    10k-particle frame of the paper's heat plate, 5 % more bytes (docs/benchmarks.md). meshio
    has no option for the level, so its module's ``zlib`` is swapped while one file is written;
    the files are standard zlib-compressed VTU either way."""
    from meshio.vtu import _vtu

    saved = _vtu.zlib
    _vtu.zlib = _Zlib1
    try:
        yield
    finally:
        _vtu.zlib = saved


def _name_components(path: Path, names: dict[str, list[str]]) -> None:
    """Add VTK's ComponentName<i> attributes to the named point-data arrays of a .vtu meshio
    wrote (meshio has no API for them; ParaView shows them in its array menus)."""
    if not names:
        return
    text = Path(path).read_bytes()
    for key, comps in names.items():
        tag = f'Name="{key}"'.encode()
        extra = " ".join(f'ComponentName{i}="{c}"' for i, c in enumerate(comps)).encode()
        if text.count(tag) != 1:
            raise RuntimeError(f"{path}: expected one DataArray named {key}")
        text = text.replace(tag, tag + b" " + extra, 1)
    Path(path).write_bytes(text)


# ----------------------------------------------------------------------------- readers
# Every read of particles.h5 goes through these, beside the writer that fixes the layout.
def open_trajectory(path: Path | str, kind: str = "SPH"):
    """``h5py.File`` of a trajectory, read-only; ArtefactError if it cannot be opened."""
    from mdsph.errors import ArtefactError

    try:
        return h5py.File(path, "r")
    except (OSError, FileNotFoundError) as exc:
        raise ArtefactError(f"{path}: cannot open the {kind} data ({exc})") from None


def output_index(stored, t: float, where: str) -> int:
    """Index of the stored output time equal to ``t`` (to 1e-9 relative); ArtefactError else."""
    from mdsph.errors import ArtefactError

    stored = np.asarray(stored, dtype=float)
    if stored.size == 0:
        raise ArtefactError(f"{where}: no output times stored")
    j = int(np.argmin(np.abs(stored - t)))
    if abs(stored[j] - t) > 1e-9 * max(1.0, abs(t)):
        raise ArtefactError(f"{where}: no output at t = {t:g} s (stored: {', '.join(f'{v:g}' for v in stored[:12])})")
    return j


def read_first_frame(part, name: str) -> np.ndarray:
    """A per-particle field that does not change (initial position, material id...): the
    time-independent dataset (layout 2), or the first frame of a time series."""
    obj = part[name]
    return obj[()] if isinstance(obj, h5py.Dataset) else obj["value"][0]


def read_probe_history(h5path: Path | str) -> dict[str, list[tuple[float, dict]]]:
    """Probe values per output time: ``{probe: [(t, {field: values}), ...]}``."""
    out: dict[str, list] = {}
    with open_trajectory(h5path) as f:
        if "observables/probes" not in f:
            return out
        for name, grp in f["observables/probes"].items():
            fields = [k for k in grp.keys() if isinstance(grp[k], h5py.Group)]
            times = grp[fields[0]]["time"][...] if fields else []
            out[name] = [(float(t), {fl: grp[fl]["value"][i] for fl in fields}) for i, t in enumerate(times)]
    return out


def read_probe_field(h5path: Path | str, probe: str, field: str, t: float,
                     axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``(x [m], value)`` of ``field`` on probe ``probe`` at output time ``t`` [s]; x is coordinate
    ``axis`` of the probe particles' initial (reference) positions."""
    from mdsph.errors import ArtefactError

    with open_trajectory(h5path) as f:
        key = f"observables/probes/{probe}"
        if key not in f:
            have = sorted(f["observables/probes"]) if "observables/probes" in f else []
            raise ArtefactError(f"{h5path}: no probe '{probe}' (have: {', '.join(have) or 'none'})")
        grp = f[key]
        if field not in grp:
            raise ArtefactError(f"{h5path}: probe '{probe}' has no field '{field}'")
        j = output_index(grp[f"{field}/time"][...], float(t), f"{h5path} probe '{probe}'")
        idx = grp["indices"][...]
        part = f["particles/all"]
        x = read_first_frame(part, "initial_position" if "initial_position" in part else "position")
        x = x[:, axis][idx].astype(float)
        return x, grp[f"{field}/value"][j].astype(float)


def read_series(h5path: Path | str, key: str) -> tuple[np.ndarray, np.ndarray]:
    """``(time, value)`` of a time series element, e.g. ``observables/energy/kinetic``; empty
    arrays if the file has no such element."""
    with open_trajectory(h5path) as f:
        if f"{key}/value" not in f:
            return np.zeros(0), np.zeros(0)
        return f[f"{key}/time"][...], f[f"{key}/value"][...]


def read_particle_fields(h5path: Path | str, names) -> dict[str, np.ndarray]:
    """Every frame of the named particle fields that the file holds (absent names are left
    out), with ``time`` (of the temperature series) and the static ``x0`` (initial positions),
    ``material_id``, ``body_id``, ``mechanical`` and ``thermal_volume`` (None if absent)."""
    with open_trajectory(h5path) as f:
        part = f["particles/all"]
        out = {"time": part["temperature/time"][...],
               "x0": read_first_frame(part, "initial_position" if "initial_position" in part else "position"),
               "material_id": read_first_frame(part, "material_id")}
        for name in ("body_id", "mechanical", "thermal_volume"):
            out[name] = read_first_frame(part, name) if name in part else None
        for name in names:
            if name in part:
                out[name] = part[f"{name}/value"][...]
    return out


def frame_times(h5path: Path | str, group: str = "particles/all") -> dict[str, np.ndarray]:
    """``{element: time}`` of every time-dependent element below ``group`` (for checking a run)."""
    out = {}
    with open_trajectory(h5path) as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Group) and {"step", "time", "value"} <= set(obj.keys()):
                out[name] = (obj["time"][...], obj["step"].shape[0], obj["value"].shape[0])
        f[group].visititems(visit)
    return out
