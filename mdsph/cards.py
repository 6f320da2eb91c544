"""Material cards: JSON files holding a material's properties with units, uncertainty and
provenance (schema ``mdsph.material_card``). Scenes reference them by path; ``fit`` writes
them from MD artefacts.

Layout (schema_version 1)::

    {"schema": "mdsph.material_card", "schema_version": 1, "name": "...",
     "properties": {"density": {"value": 1360.0, "unit": "kg/m^3", "uncertainty": 5.0}, ...},
     "stress_strain": {"a": ..., "b": ..., "c": ..., "unit": "Pa"}    (optional)
     "provenance": {...}, "flags": [...]}

Property keys are the scene's material keys (density, specific_heat, conductivity,
youngs_modulus, poisson_ratio, bulk_modulus, thermal_expansion, yield_stress), in SI.
``uncertainty`` is optional (null: not known).

Optional sections (all SI; checked when present, ignored by the thermal solver):

- ``stress_strain``: ``{a, b, c, unit: "Pa"}`` of sigma = a eps^2 + b eps + c (tension
  positive, engineering strain), optionally ``uncertainty {a, b, c}`` and ``strain_range
  [lo, hi]`` (where the fit holds). The tangent modulus is E(eps) = 2 a eps + b, E0 = b.
- ``eos``: ``{form, bulk_modulus, rho0, p0, unit: "Pa"}`` of the linear EOS
  p_r = K (rho/rho0 - 1) (p_r the hydrostatic stress, tension positive; p0 the intercept
  of the p_r(dV/V) fit).
- ``thermal_expansion_fit``: ``{a, b, c, unit: {a: "m/K^2", b: "m/K", c: "m"},
  reference_temperature, alpha_temperature, ...}`` of L(T) = a T^2 + b T + c, with
  alpha(T) = (L(T) - L(T0)) / (L(T0) (T - T0)); ``properties.thermal_expansion`` is alpha at
  ``alpha_temperature``.
- ``fit_residuals``: per fit ``{rms, max_abs, n_points, unit}``.
- ``flags``: list of strings; ``"smoke"`` marks a card made from reduced smoke MD runs
  whose numbers are not physical.

:func:`read_card` returns ``{property: SI value}`` plus ``stress_strain`` (when present)
and ``_card_name``; :func:`read_card_document` the whole checked document.
"""
from __future__ import annotations

import math
from pathlib import Path

from .artefacts import read_artefact
from .errors import ArtefactError

PROPERTY_UNITS = {
    "density": "kg/m^3",
    "specific_heat": "J/(kg K)",
    "conductivity": "W/(m K)",
    "youngs_modulus": "Pa",
    "poisson_ratio": "1",
    "bulk_modulus": "Pa",
    "thermal_expansion": "1/K",
    "yield_stress": "Pa",
}


def _num(value, where: str) -> float:
    if isinstance(value, bool):
        raise ArtefactError(f"{where} is {json_bool(value)} (a boolean); it must be a finite number")
    if not isinstance(value, (int, float)):
        raise ArtefactError(f"{where} has a non-numeric value {value!r} (a JSON number is expected)")
    out = float(value)
    if not math.isfinite(out):
        raise ArtefactError(f"{where} is {value!r} (must be a finite number)")
    return out


def json_bool(v: bool) -> str:
    return "true" if v else "false"


#: properties that must be strictly positive
POSITIVE = ("density", "specific_heat", "conductivity", "youngs_modulus", "bulk_modulus", "yield_stress")


def check_card(doc: dict, path: Path | str) -> dict:
    """Check a card document (already known to be a ``mdsph.material_card``); returns
    ``{property: SI value}``. Raises ArtefactError naming ``path`` and the key at fault."""
    props = doc.get("properties")
    if not isinstance(props, dict) or not props:
        raise ArtefactError(f"{path}: material card has no 'properties'")
    out: dict = {}
    for key, entry in props.items():
        if key not in PROPERTY_UNITS:
            raise ArtefactError(f"{path}: unknown property '{key}' (allowed: {', '.join(PROPERTY_UNITS)})")
        value = entry.get("value") if isinstance(entry, dict) else entry
        if isinstance(value, bool):
            raise ArtefactError(f"{path}: property '{key}' is {json_bool(value)} (a boolean); it must be a number")
        if not isinstance(value, (int, float)):
            raise ArtefactError(f"{path}: property '{key}' has a non-numeric value {value!r} "
                                f"(a JSON number is expected)")
        value = float(value)
        if not math.isfinite(value):
            raise ArtefactError(f"{path}: property '{key}' is {value} (must be a finite number)")
        if key in POSITIVE and value <= 0:
            raise ArtefactError(f"{path}: property '{key}' is {value:g}; it must be > 0")
        if key == "poisson_ratio" and not -1.0 < value < 0.5:
            raise ArtefactError(f"{path}: property 'poisson_ratio' is {value:g}; it must lie in (-1, 0.5)")
        unit = entry.get("unit") if isinstance(entry, dict) else None
        if unit is not None and unit != PROPERTY_UNITS[key]:
            raise ArtefactError(f"{path}: property '{key}' is in '{unit}', expected SI '{PROPERTY_UNITS[key]}'")
        unc = entry.get("uncertainty") if isinstance(entry, dict) else None
        if unc is not None and _num(unc, f"{path}: property '{key}' uncertainty") < 0:
            raise ArtefactError(f"{path}: property '{key}' has a negative uncertainty {unc!r}")
        out[key] = value
    ss = doc.get("stress_strain")
    if ss is not None:
        if not isinstance(ss, dict):
            raise ArtefactError(f"{path}: 'stress_strain' must be a mapping {{a, b, c, unit}}")
        for k in ("a", "b", "c"):
            if k not in ss:
                raise ArtefactError(f"{path}: 'stress_strain' lacks coefficient '{k}' (sigma = a eps^2 + b eps + c)")
            _num(ss[k], f"{path}: 'stress_strain.{k}'")
        if ss.get("unit", "Pa") != "Pa":
            raise ArtefactError(f"{path}: 'stress_strain' is in '{ss.get('unit')}', expected SI 'Pa'")
    for section in ("eos", "thermal_expansion_fit", "fit_residuals", "provenance", "comparison"):
        if doc.get(section) is not None and not isinstance(doc[section], dict):
            raise ArtefactError(f"{path}: '{section}' must be a mapping")
    flags = doc.get("flags", [])
    if flags is not None and (not isinstance(flags, list) or not all(isinstance(f, str) for f in flags)):
        raise ArtefactError(f"{path}: 'flags' must be a list of strings")
    return out


def read_card_document(path: Path | str) -> dict:
    """Read and check a material card; returns the whole JSON document."""
    path = Path(path)
    doc = read_artefact(path, "mdsph.material_card")
    check_card(doc, path)
    return doc


def read_card(path: Path | str) -> dict:
    """Read and check a material card; returns ``{key: value}`` of its SI properties (plus
    ``stress_strain`` when present, and ``_card_name``). Raises ArtefactError on any defect."""
    path = Path(path)
    doc = read_artefact(path, "mdsph.material_card")
    out = check_card(doc, path)
    if "stress_strain" in doc and doc["stress_strain"] is not None:
        out["stress_strain"] = doc["stress_strain"]
    out["_card_name"] = doc.get("name", path.stem)
    return out
