"""Artefacts: atomic writes, JSON summaries with provenance, checked reads.

Every stage writes ``summary.json`` into its output directory *last*; its presence with
``"status": "complete"`` marks a finished run. A summary records::

    schema, schema_version      what kind of artefact and which layout version
    code_version                package version + git commit
    config, config_path         the fully resolved config that made it
    inputs                      [{path, sha256, schema, schema_version}] of everything read
    wall_time_s, created        cost and date
    provenance                  host, CPU, OS, Python and package versions, command line
    results                     the stage's key numbers
    files                       data files written next to it, with their sha256
"""
from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Iterator

from . import code_version
from .errors import ArtefactError, OutputDirError
from .provenance import provenance

SUMMARY_NAME = "summary.json"

_UMASK = os.umask(0)
os.umask(_UMASK)

#: current layout version of every artefact kind this code writes (bump on a breaking change)
SCHEMA_VERSIONS: dict[str, int] = {
    "mdsph.simulate": 2,     # 2: particles.h5 step = integration step, units, static fields as datasets
    "mdsph.equilibrate": 2,   # 2: results keys with unit suffixes (RESULT_RENAMES)
    "mdsph.tensile": 2,      # 2: results.mode (uniaxial_strain | uniaxial_stress), lateral strains/stresses
    "mdsph.bulk": 1,
    "mdsph.conductivity": 3,  # 2: NPT segment (results.npt), kappa_sem of the blocks, fit_region, /blocks;
                              # 3: results keys with unit suffixes
    "mdsph.expansion": 2,     # 2: results keys with unit suffixes
    "mdsph.fit": 2,           # 2: results keys with unit suffixes
    "mdsph.material_card": 1,
    "mdsph.fdm": 1,
    "mdsph.checkpoint": 3,   # 2: separate heat neighbour list (nbr_h, cnt_h); 3: particles.h5 layout 2
    "mdsph.insulation_report": 1,
    "mdsph.card_uncertainty": 1,
    "mdsph.study": 1,
}

#: oldest layout version this code still reads, where it is not 1 (older files are refused with
#: the reason, instead of being misread)
MIN_READABLE: dict[str, tuple[int, str]] = {
    "mdsph.simulate": (2, "its particles.h5 has the layout-1 H5MD (step = output index, static fields "
                          "per frame, no units, field 'thermal_stress')"),
}


# ------------------------------------------------------------------ atomic writes
@contextlib.contextmanager
def atomic_path(path: Path | str) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success rename it over ``path``.

    On an exception the temporary file is removed and ``path`` is left untouched, so a
    failed write never destroys the last good artefact.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        with open(tmp_path, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp_path, 0o666 & ~_UMASK)   # mkstemp makes 0600; give artefacts the usual mode
        os.replace(tmp_path, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def atomic_write_text(path: Path | str, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def _json_default(obj: Any):
    import numpy as np

    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _clean_nonfinite(obj: Any):
    """JSON has no NaN/inf: store them as strings so files stay standard JSON."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    if isinstance(obj, dict):
        return {k: _clean_nonfinite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean_nonfinite(v) for v in obj]
    return obj


def atomic_write_json(path: Path | str, data: Any) -> Path:
    text = json.dumps(_clean_nonfinite(json.loads(json.dumps(data, default=_json_default))),
                      indent=2, sort_keys=False, allow_nan=False)
    return atomic_write_text(path, text + "\n")


def sha256_file(path: Path | str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


# -------------------------------------------------------------------- out dirs
def prepare_out_dir(out: Path | str, *, force: bool = False, resume: bool = False) -> Path:
    """Create ``out`` and check it is writable and does not hold a finished run.

    A finished run (``summary.json`` with status complete) is kept unless ``force``.
    """
    out = Path(out)
    summary = out / SUMMARY_NAME
    if summary.exists() and not force:
        try:
            status = json.loads(summary.read_text()).get("status")
        except (OSError, ValueError):
            status = None
        if status == "complete" and not resume:
            raise OutputDirError(
                f"{out}: holds a finished run ({SUMMARY_NAME}); pass --force to overwrite it "
                f"or choose another --out")
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".mdsph-write-probe.", dir=out)   # O_EXCL: never follows a link
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputDirError(f"{out}: output directory is not writable ({exc.strerror})") from None
    return out


def check_writable(out: Path | str) -> None:
    """Fail early (before any work) when ``out`` or its nearest existing parent is unwritable."""
    p = Path(out).resolve()
    while not p.exists():
        p = p.parent
    if not p.is_dir():
        if p == Path(out).resolve():
            raise OutputDirError(f"{out}: exists and is not a directory; choose another --out")
        raise OutputDirError(f"{out}: output directory is not writable ({p} is not a directory)")
    if not os.access(p, os.W_OK | os.X_OK):
        raise OutputDirError(f"{out}: output directory is not writable ({p} is read-only)")


# -------------------------------------------------------------------- summaries
def input_record(path: Path | str, schema: str | None = None, schema_version: int | None = None) -> dict:
    path = Path(path)
    return {"path": str(path), "sha256": sha256_file(path), "schema": schema,
            "schema_version": schema_version}


def write_summary(out_dir: Path | str, *, schema: str, config: dict, config_path: str | None,
                  inputs: list[dict], results: dict, wall_time_s: float,
                  files: list[Path | str] = (), status: str = "complete",
                  extra: dict | None = None) -> Path:
    out_dir = Path(out_dir)
    file_records = []
    for f in files:
        f = Path(f)
        file_records.append({"path": f.name if f.parent == out_dir else str(f.relative_to(out_dir)),
                             "sha256": sha256_file(f)})
    doc = {
        "schema": schema,
        "schema_version": SCHEMA_VERSIONS[schema],
        "status": status,
        "code_version": code_version(),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "config_path": config_path,
        "config": config,
        "inputs": inputs,
        "wall_time_s": round(float(wall_time_s), 4),
        "results": results,
        "files": file_records,
        "provenance": provenance(),
    }
    if extra:
        doc.update(extra)
    return atomic_write_json(out_dir / SUMMARY_NAME, doc)


#: The unit-suffix rule of summary ``results`` (docs/artefacts.md): a key holding a dimensional
#: number (or a list of them) ends in its SI unit (``_Pa``, ``_K``, ``_kg_m3``, ``_W_mK``,
#: ``_per_K``, ``_m``, ``_s``, ...); dimensionless numbers, counts, flags, strings and nested
#: records carry none. Keys renamed to follow it, per schema: (the version that introduced the
#: new names, {old name: new name}). :func:`read_artefact` maps the old names of an older
#: artefact to the new ones, so every reader uses the new names only.
RESULT_RENAMES: dict[str, tuple[int, dict[str, str]]] = {
    "mdsph.equilibrate": (2, {
        "density_mean": "density_mean_kg_m3", "density_std": "density_std_kg_m3",
        "temperature_mean": "temperature_mean_K", "pressure_mean": "pressure_mean_Pa",
        "pressure_std": "pressure_std_Pa"}),
    "mdsph.conductivity": (3, {
        "kappa": "kappa_W_mK", "kappa_std": "kappa_std_W_mK", "kappa_sem": "kappa_sem_W_mK",
        "kappa_blocks": "kappa_blocks_W_mK", "kappa_mean_profile": "kappa_mean_profile_W_mK",
        "kappa_slab_formula": "kappa_slab_formula_W_mK", "heat_flux": "heat_flux_W_m2",
        "temperature_gradient": "temperature_gradient_K_per_m",
        "slab_temperature_difference": "slab_temperature_difference_K",
        "slab_temperature_difference_sem": "slab_temperature_difference_sem_K",
        "slab_temperature_difference_std": "slab_temperature_difference_std_K",
        "hot_slab_temperature": "hot_slab_temperature_K", "cold_slab_temperature": "cold_slab_temperature_K"}),
    "mdsph.expansion": (2, {"reference_temperature": "reference_temperature_K", "pressure": "pressure_Pa"}),
    "mdsph.fit": (2, {
        "density": "density_kg_m3", "specific_heat": "specific_heat_J_kgK", "conductivity": "conductivity_W_mK",
        "youngs_modulus": "youngs_modulus_Pa", "bulk_modulus": "bulk_modulus_Pa",
        "thermal_expansion": "thermal_expansion_per_K", "yield_stress": "yield_stress_Pa",
        "density_uncertainty": "density_uncertainty_kg_m3", "specific_heat_uncertainty": "specific_heat_uncertainty_J_kgK",
        "conductivity_uncertainty": "conductivity_uncertainty_W_mK",
        "youngs_modulus_uncertainty": "youngs_modulus_uncertainty_Pa",
        "bulk_modulus_uncertainty": "bulk_modulus_uncertainty_Pa",
        "thermal_expansion_uncertainty": "thermal_expansion_uncertainty_per_K",
        "yield_stress_uncertainty": "yield_stress_uncertainty_Pa", "stress_strain": "stress_strain_Pa",
        "alpha_temperature": "alpha_temperature_K"}),
}


def upgrade_results(schema: str, version, results):
    """``results`` of a ``schema`` artefact of schema ``version`` with the current key names
    (:data:`RESULT_RENAMES`); a current artefact's results are returned unchanged."""
    spec = RESULT_RENAMES.get(schema)
    if spec is None or not isinstance(results, dict) or not isinstance(version, int) or version >= spec[0]:
        return results
    out = {}
    for k, v in results.items():
        new = spec[1].get(k)
        out[new if new is not None and new not in results else k] = v
    return out


def read_artefact(path: Path | str, expected_schema: str | tuple[str, ...],
                  *, require_complete: bool = True) -> dict:
    """Read a JSON artefact (a summary, or a directory holding one) and check its kind.

    Raises :class:`ArtefactError` naming the file when it is missing, unreadable, of
    another schema, of a newer (unknown) schema version, or an unfinished run.
    """
    path = Path(path)
    if path.is_dir():
        path = path / SUMMARY_NAME
    expected = (expected_schema,) if isinstance(expected_schema, str) else tuple(expected_schema)
    if not path.exists():
        raise ArtefactError(f"{path}: artefact not found (expected a {' or '.join(expected)} artefact; "
                            f"run that stage first or fix the path)")
    from .safeio import load_json_text, read_input_bytes

    data = read_input_bytes(path, ArtefactError, what="artefact")
    try:
        doc = load_json_text(data.decode("utf-8"), path)
    except UnicodeDecodeError as exc:
        raise ArtefactError(f"{path}: artefact is corrupt (not UTF-8 JSON: byte 0x{data[exc.start]:02x} "
                            f"at offset {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise ArtefactError(f"{path}: artefact is corrupt or truncated (invalid JSON at line "
                            f"{exc.lineno}: {exc.msg})") from None
    if not isinstance(doc, dict) or "schema" not in doc:
        raise ArtefactError(f"{path}: not an mdsph artefact (no 'schema' field)")
    schema = doc.get("schema")
    if schema not in expected:
        raise ArtefactError(f"{path}: artefact is of kind '{schema}', expected {' or '.join(expected)}")
    version = doc.get("schema_version")
    known = SCHEMA_VERSIONS.get(schema)
    oldest, why = MIN_READABLE.get(schema, (1, ""))
    if isinstance(version, int) and known is not None and 1 <= version < oldest:
        raise ArtefactError(f"{path}: '{schema}' schema version {version} was written by an older mdsph: {why}; "
                            f"this code reads versions {oldest}..{known} -- re-run that stage (with --force)")
    if not isinstance(version, int) or known is None or version > known or version < 1:
        raise ArtefactError(f"{path}: '{schema}' schema version {version!r} is not supported by this "
                            f"code (supports {oldest}..{known}); upgrade mdsph or re-run that stage")
    if require_complete and doc.get("status", "complete") != "complete":
        raise ArtefactError(f"{path}: artefact is from an unfinished run (status {doc.get('status')!r})")
    if "results" in doc:
        doc["results"] = upgrade_results(schema, version, doc["results"])
    return doc
