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

The file is written under a temporary name and renamed into place when closed, so a crash
never leaves a half-written ``particles.h5`` where a good one stood.
"""
from __future__ import annotations

import contextlib
import os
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
    """The partial trajectory does not hold the frames the checkpoint says were written."""


class H5MDWriter:
    def __init__(self, path: Path, dim: int, n: int, box_lo, box_hi, parameters: dict,
                 resume_frames: int | None = None, element_attrs: dict[str, dict] | None = None):
        self.path = Path(path)
        out = self.path.parent
        safe_subpath(out, self.path.name)
        self.tmp = safe_subpath(out, f".{self.path.name}.partial")
        self.n = n
        self.dim = dim
        #: extra attributes of an element's value dataset (e.g. stress: components)
        self.element_attrs = element_attrs or {}
        #: (parent group path, element name) -> its (step, time, value) datasets: an append then
        #: costs its 6 dataset operations, not 8 name lookups besides (3x faster: docs/benchmarks.md)
        self._elements: dict[tuple[str, str], tuple] = {}
        self._probes: set[str] = set()        # probes whose indices and s are written
        if resume_frames is not None:
            if not self.tmp.exists() and self.path.exists() and not self.path.is_symlink():
                os.replace(self.path, self.tmp)       # interrupted after the trajectory was closed
            if not self.tmp.exists() and resume_frames > 0:
                raise ResumeMismatch(f"{self.tmp}: missing")
            if self.tmp.exists():
                try:
                    self.f = h5py.File(self.tmp, "a")
                except OSError as exc:
                    raise ResumeMismatch(f"{self.tmp}: unreadable ({exc})") from None
                try:
                    self._truncate(resume_frames)
                except BaseException:
                    self.f.close()
                    raise
                return
        if self.tmp.is_symlink() or self.tmp.exists():
            self.tmp.unlink()                          # a stale partial, or a planted link (never followed)
        self.f = h5py.File(self.tmp, "w-")             # O_EXCL: fails rather than follow a link
        h5 = self.f.create_group("h5md")
        h5.attrs["version"] = np.array([1, 1], dtype=np.int32)
        a = h5.create_group("author")
        a.attrs["name"] = "mdsph user"
        c = h5.create_group("creator")
        c.attrs["name"] = "mdsph"
        c.attrs["version"] = __version__
        units = h5.create_group("modules/units")
        units.attrs["version"] = np.array([1, 0], dtype=np.int32)
        units.attrs["system"] = _str("SI")
        part = self.f.create_group("particles/all")
        box = part.create_group("box")
        box.attrs["dimension"] = np.int32(dim)
        box.attrs["boundary"] = np.array(["none"] * dim, dtype="S8")
        box.create_dataset("edges", data=np.asarray(box_hi) - np.asarray(box_lo)).attrs["unit"] = _str("m")
        box.create_dataset("offset", data=np.asarray(box_lo)).attrs["unit"] = _str("m")
        par = self.f.create_group("parameters")
        for k, v in parameters.items():
            par.attrs[k] = v
        par.attrs["mdsph_layout"] = np.int32(LAYOUT_VERSION)

    def _truncate(self, frames: int):
        """Drop frames written after the checkpoint being resumed (they will be rewritten);
        refuse (ResumeMismatch) when a series holds fewer frames than the checkpoint says."""
        short: list[str] = []
        seen = [0]

        def visit(name, obj):
            if isinstance(obj, h5py.Group) and {"step", "time", "value"} <= set(obj.keys()):
                seen[0] += 1
                for key in ("step", "time", "value"):
                    ds = obj[key]
                    if ds.shape[0] < frames and name.startswith("particles/"):
                        short.append(f"{name}/{key}: {ds.shape[0]} < {frames}")
                    if ds.shape[0] > frames:
                        ds.resize((frames, *ds.shape[1:]))
        self.f.visititems(visit)
        if short or (frames > 0 and seen[0] == 0):
            raise ResumeMismatch("; ".join(short) or "no series")

    def write_series(self, path: str, step: int, time: float, value) -> None:
        """Append one value to a time series under ``path`` (e.g. observables/energy/kinetic)."""
        parent, _, name = path.rpartition("/")
        arr = np.asarray(value, dtype=float)
        self._append(self._element(parent, name, arr.shape, arr.dtype), step, time, arr)

    def _element(self, parent: str, name: str, shape_tail: tuple, dtype) -> tuple:
        """The (step, time, value) datasets of the element ``parent/name`` (created on first use)."""
        key = (parent, name)
        ds = self._elements.get(key)
        if ds is None:
            g = self._series(self.f.require_group(parent), name, shape_tail, dtype)
            ds = self._elements[key] = (g["step"], g["time"], g["value"])
        return ds

    def _series(self, group: h5py.Group, name: str, shape_tail: tuple, dtype):
        if name in group:
            return group[name]
        unit = field_unit(name, self.dim)
        g = group.create_group(name)
        g.create_dataset("step", shape=(0,), maxshape=(None,), dtype=np.int64)
        g.create_dataset("time", shape=(0,), maxshape=(None,), dtype=np.float64).attrs["unit"] = _str("s")
        v = g.create_dataset("value", shape=(0, *shape_tail), maxshape=(None, *shape_tail), dtype=dtype,
                             chunks=(1, *shape_tail) if shape_tail else True, compression="gzip",
                             compression_opts=1)
        v.attrs["unit"] = _str(unit)
        for k, a in self.element_attrs.get(name, {}).items():
            v.attrs[k] = a
        return g

    def write_static(self, fields: dict[str, np.ndarray]) -> None:
        """Time-independent fields as plain datasets under particles/all (written once; on a
        resume they are there already and must be unchanged)."""
        part = self.f["particles/all"]
        for name, arr in fields.items():
            arr = np.asarray(arr)
            if name in part:
                if not (isinstance(part[name], h5py.Dataset) and np.array_equal(part[name][()], arr)):
                    raise ResumeMismatch(f"particles/all/{name}: differs from this run's")
                continue
            ds = part.create_dataset(name, data=arr)
            ds.attrs["unit"] = _str(field_unit(name, self.dim))

    @staticmethod
    def _append(ds: tuple, step: int, time: float, value: np.ndarray):
        d_step, d_time, d_value = ds
        k = d_step.shape[0]
        d_step.resize((k + 1,))
        d_step[k] = step
        d_time.resize((k + 1,))
        d_time[k] = time
        d_value.resize((k + 1, *d_value.shape[1:]))
        d_value[k] = value

    def write_frame(self, step: int, time: float, fields: dict[str, np.ndarray]):
        need = sum(np.asarray(a).nbytes for a in fields.values())
        ensure_room(self.tmp, 2 * need, os.path.getsize(self.tmp))
        for name, arr in fields.items():
            arr = np.asarray(arr)
            self._append(self._element("particles/all", name, arr.shape, arr.dtype), step, time, arr)

    def write_probe(self, name: str, indices: np.ndarray, s: np.ndarray, step: int, time: float,
                    fields: dict[str, np.ndarray]):
        parent = f"observables/probes/{name}"
        if parent not in self._probes:
            grp = self.f.require_group(parent)
            if "indices" not in grp:
                grp.create_dataset("indices", data=indices).attrs["unit"] = _str("1")
                grp.create_dataset("s", data=s).attrs["unit"] = _str("m")
            self._probes.add(parent)
        for fname, arr in fields.items():
            arr = np.asarray(arr)[indices]
            self._append(self._element(parent, fname, arr.shape, arr.dtype), step, time, arr)

    def flush(self):
        self.f.flush()

    def close(self, keep: bool = True, publish: bool = True):
        """Close; ``publish`` renames the partial file to its final name, ``keep=False``
        deletes it, ``publish=False`` leaves it for a resume."""
        self.f.close()
        if not keep:
            self.tmp.unlink(missing_ok=True)
        elif publish:
            # a canonical copy (every dataset written whole, in name order): an appended-to,
            # truncated and resumed file and an uninterrupted one become the same bytes
            ensure_room(self.path, os.path.getsize(self.tmp))
            with atomic_path(self.path) as tmp:
                canonical_copy(self.tmp, tmp)
            self.tmp.unlink()


def canonical_copy(src: Path, dst: Path) -> None:
    """Copy an HDF5 file object by object in sorted name order, each dataset written in one
    piece with its dtype, chunking, compression and maxshape (deterministic bytes)."""
    def attrs(a, b):
        for k in sorted(a.attrs.keys()):
            b.attrs[k] = a.attrs[k]

    def copy(a, b):
        attrs(a, b)
        for name in sorted(a.keys()):
            obj = a[name]
            if isinstance(obj, h5py.Group):
                copy(obj, b.create_group(name))
            else:
                kw = {}
                if obj.chunks is not None:
                    kw.update(chunks=obj.chunks, maxshape=obj.maxshape)
                if obj.compression is not None:
                    kw.update(compression=obj.compression, compression_opts=obj.compression_opts)
                if obj.chunks is not None and obj.compression is not None and obj.size > 0 \
                        and hasattr(obj.id, "get_chunk_info"):
                    # compressed chunks are copied as stored bytes (no recompression: ~free)
                    ds = b.create_dataset(name, shape=obj.shape, dtype=obj.dtype, **kw)
                    for i in range(obj.id.get_num_chunks()):
                        info = obj.id.get_chunk_info(i)
                        mask, raw = obj.id.read_direct_chunk(info.chunk_offset)
                        ds.id.write_direct_chunk(info.chunk_offset, raw, mask)
                else:
                    ds = b.create_dataset(name, data=obj[()], dtype=obj.dtype, **kw)
                attrs(obj, ds)

    with h5py.File(src, "r") as fa, h5py.File(dst, "w", track_order=False) as fb:
        copy(fa, fb)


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
