"""H5MD 1.1 (https://www.nongnu.org/h5md/h5md.html) conformance check of a file, and a reader
helper that accepts an element either as a time-dependent group or as a plain dataset.

``check_h5md(path)`` returns the list of problems (empty: the file conforms). What it checks:

* ``/h5md``: attribute ``version`` = integer [1, 1] (or [1, 0]); subgroups ``author`` (attribute
  ``name``) and ``creator`` (attributes ``name``, ``version``), both strings; when
  ``/h5md/modules/units`` is present, its ``version`` is an integer pair;
* root objects only among ``h5md``, ``particles``, ``observables``, ``connectivity``,
  ``parameters`` (a warning-level problem otherwise);
* every ``/particles/<group>``: a ``box`` group with attribute ``dimension`` (1, 2 or 3) and
  ``boundary`` (``dimension`` strings, each "periodic" or "none"; ``edges`` required when one is
  periodic, of shape [dimension] or [dimension][dimension] or a time-dependent element);
* every element (a dataset, or a group holding ``value``) below ``/particles/<group>`` and
  ``/observables`` (subgroups recursed): a time-dependent one has an integer ``step`` (a
  vector with one entry per ``value`` row, strictly increasing, or a scalar), an optional
  ``time`` of the same length (float) with a ``unit`` attribute when ``require_units``;
  ``position``/``velocity`` values are [frames][N][dimension];
* with ``require_units`` (mdsph's own promise, docs/artefacts.md): every element's value (or
  dataset) has a string ``unit`` attribute, and the units module is declared.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

ROOT_GROUPS = {"h5md", "particles", "observables", "connectivity", "parameters"}


def _s(v) -> str | None:
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.bytes_):
        return bytes(v).decode()
    if isinstance(v, str):
        return v
    if isinstance(v, np.ndarray) and v.shape == () and v.dtype.kind in "SUO":
        return _s(v[()])
    return None


def is_element_group(obj) -> bool:
    import h5py

    return isinstance(obj, h5py.Group) and "value" in obj


def element(group, name: str, frame: int | None = None):
    """The value of element ``name`` of ``group``: a plain (time-independent) dataset whole,
    or row ``frame`` of a time-dependent one (all rows when ``frame`` is None)."""
    import h5py

    obj = group[name]
    if isinstance(obj, h5py.Dataset):
        return obj[()]
    return obj["value"][...] if frame is None else obj["value"][frame]


def check_h5md(path: Path | str, *, require_units: bool = True) -> list[str]:
    import h5py

    problems: list[str] = []
    with h5py.File(path, "r") as f:
        if "h5md" not in f or not isinstance(f["h5md"], h5py.Group):
            return ["/h5md: missing (required)"]
        h = f["h5md"]
        v = h.attrs.get("version")
        if v is None or np.asarray(v).dtype.kind not in "iu" or np.asarray(v).shape != (2,) \
                or int(np.asarray(v)[0]) != 1 or int(np.asarray(v)[1]) not in (0, 1):
            problems.append(f"/h5md: attribute version must be integer [1, 1], got {v!r}")
        for grp, attrs in (("author", ("name",)), ("creator", ("name", "version"))):
            if grp not in h or not isinstance(h[grp], h5py.Group):
                problems.append(f"/h5md/{grp}: missing (required)")
                continue
            for a in attrs:
                if _s(h[grp].attrs.get(a)) is None:
                    problems.append(f"/h5md/{grp}: attribute {a} missing or not a string")
        has_units_module = "modules" in h and "units" in h["modules"]
        if has_units_module:
            uv = np.asarray(h["modules/units"].attrs.get("version", []))
            if uv.shape != (2,) or uv.dtype.kind not in "iu":
                problems.append(f"/h5md/modules/units: attribute version must be an integer pair, got {uv!r}")
        elif require_units:
            problems.append("/h5md/modules/units: missing (the file uses unit attributes)")
        for name in f:
            if name not in ROOT_GROUPS:
                problems.append(f"/{name}: not an H5MD root group ({', '.join(sorted(ROOT_GROUPS))})")

        if "particles" in f:
            for gname, g in f["particles"].items():
                where = f"/particles/{gname}"
                if not isinstance(g, h5py.Group):
                    problems.append(f"{where}: must be a group")
                    continue
                dim = _check_box(g, where, problems)
                for ename, obj in g.items():
                    if ename == "box":
                        continue
                    _check_element(obj, f"{where}/{ename}", problems, require_units,
                                   dim if ename in ("position", "velocity", "image", "force") else None)
        if "observables" in f:
            _walk_observables(f["observables"], "/observables", problems, require_units)
    return problems


def _check_box(g, where: str, problems: list[str]) -> int | None:
    import h5py

    if "box" not in g or not isinstance(g["box"], h5py.Group):
        problems.append(f"{where}/box: missing (required in every particles group)")
        return None
    box = g["box"]
    dim = box.attrs.get("dimension")
    if dim is None or np.asarray(dim).dtype.kind not in "iu" or int(dim) not in (1, 2, 3):
        problems.append(f"{where}/box: attribute dimension must be an integer 1..3, got {dim!r}")
        return None
    dim = int(dim)
    bnd = box.attrs.get("boundary")
    names = [_s(b) for b in np.atleast_1d(bnd)] if bnd is not None else []
    if len(names) != dim or any(n not in ("periodic", "none") for n in names):
        problems.append(f"{where}/box: attribute boundary must be {dim} strings 'periodic'|'none', got {bnd!r}")
    if "periodic" in names and "edges" not in box:
        problems.append(f"{where}/box: edges required for a periodic boundary")
    if "edges" in box and isinstance(box["edges"], h5py.Dataset) and box["edges"].shape not in ((dim,), (dim, dim)):
        problems.append(f"{where}/box/edges: shape {box['edges'].shape}, expected ({dim},) or ({dim}, {dim})")
    return dim


def _walk_observables(g, where: str, problems: list[str], require_units: bool) -> None:
    import h5py

    for name, obj in g.items():
        if isinstance(obj, h5py.Dataset) or is_element_group(obj):
            _check_element(obj, f"{where}/{name}", problems, require_units, None)
        else:
            _walk_observables(obj, f"{where}/{name}", problems, require_units)


def _check_element(obj, where: str, problems: list[str], require_units: bool, vector_dim: int | None) -> None:
    import h5py

    if isinstance(obj, h5py.Dataset):
        if require_units and _s(obj.attrs.get("unit")) is None:
            problems.append(f"{where}: no unit attribute")
        return
    if not is_element_group(obj):
        problems.append(f"{where}: neither a dataset nor a time-dependent group (no value)")
        return
    value = obj["value"]
    if "step" not in obj:
        problems.append(f"{where}: time-dependent element without step")
        return
    step = obj["step"]
    if step.dtype.kind not in "iu":
        problems.append(f"{where}/step: must be integer, is {step.dtype}")
    frames = value.shape[0] if value.ndim else 0
    if step.shape == ():
        pass                                   # fixed-interval sampling (step increment)
    elif step.shape != (frames,):
        problems.append(f"{where}/step: {step.shape[0]} entries for {frames} values")
    elif frames > 1 and not np.all(np.diff(step[...]) > 0):
        problems.append(f"{where}/step: not strictly increasing ({step[...].tolist()[:6]}...)")
    if "time" in obj:
        tm = obj["time"]
        if tm.shape not in ((), (frames,)):
            problems.append(f"{where}/time: {tm.shape} for {frames} values")
        if tm.dtype.kind not in "fiu":
            problems.append(f"{where}/time: must be numeric, is {tm.dtype}")
        if require_units and _s(tm.attrs.get("unit")) is None:
            problems.append(f"{where}/time: no unit attribute")
    if require_units and _s(value.attrs.get("unit")) is None:
        problems.append(f"{where}/value: no unit attribute")
    if vector_dim is not None and (value.ndim != 3 or value.shape[2] != vector_dim):
        problems.append(f"{where}/value: shape {value.shape}, expected (frames, N, {vector_dim})")
