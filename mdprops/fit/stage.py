"""Driver of ``mdsph fit``: read the five MD artefacts, fit, write card.json + data.h5 + plots.

Order matters: every input is read and checked and every fit done *before* anything is
written, so a bad input stops the stage with one message and an untouched output dir.
"""
from __future__ import annotations

import datetime as _dt
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from mdsph import code_version
from mdsph.artefacts import (RESULT_RENAMES, SCHEMA_VERSIONS, atomic_path, atomic_write_json, input_record,
                             read_artefact, sha256_file)
from mdsph.cards import check_card
from mdsph.errors import ArtefactError, ConfigError, MdsphError
from mdsph.stages import MD_STAGES as STAGES  # the artefacts fit reads, one per MD stage
from mdsph.stages import stage as stage_spec

from . import fitting as F
from .config import FitConfig

#: accepted spellings of the `unit` attribute of the datasets read (absent: accepted)
_UNITS = {"Pa": {"Pa"}, "m": {"m"}, "K": {"K"}, "s": {"s"},
          "kg/m^3": {"kg/m^3", "kg m^-3", "kg/m3"}, "1": {"1", "", "-", "dimensionless"}}


class FitError(MdsphError):
    """A fit that cannot be made or gives an unphysical result."""


# ------------------------------------------------------------------------ inputs
@dataclass
class StageInput:
    stage: str
    summary_path: Path
    summary: dict
    data_path: Path
    data: dict = field(default_factory=dict)   # dataset path -> np.ndarray
    attrs: dict = field(default_factory=dict)  # dataset/group path -> {attr: value}

    @property
    def smoke(self) -> bool:
        return bool((self.summary.get("results") or {}).get("smoke", False))

    def record(self) -> dict:
        s = self.summary
        return {"stage": self.stage, "path": str(self.summary_path), "sha256": sha256_file(self.summary_path),
                "schema": s.get("schema"), "schema_version": s.get("schema_version"),
                "code_version": s.get("code_version"), "created": s.get("created"),
                "config_path": s.get("config_path"), "smoke": self.smoke,
                "force_field": (s.get("results") or {}).get("force_field"),
                "data": {"path": str(self.data_path), "sha256": sha256_file(self.data_path)}}


def _resolve(path: Path, config_path: str | None) -> Path:
    from mdsph.config import resolve_input_path

    return resolve_input_path(path, config_path, key="inputs")


def _same_lengths(inp: StageInput, names: list[str]) -> None:
    """Series read together (same parent group) must have one length."""
    by_parent: dict[str, list[str]] = {}
    for n in names:
        by_parent.setdefault(n.rsplit("/", 1)[0], []).append(n)
    for parent, group in by_parent.items():
        lengths = {n: len(inp.data[n]) for n in group if n in inp.data}
        if len(set(lengths.values())) > 1:
            txt = ", ".join(f"'{n}' {k}" for n, k in lengths.items())
            raise ArtefactError(f"{inp.data_path}: datasets of '{parent}' differ in length ({txt}); "
                                f"they must be one series each")


def _read_h5(inp: StageInput, wanted: dict[str, str], groups: tuple[str, ...] = (),
             optional: dict[str, str] | None = None) -> None:
    """Load datasets ``{path: unit}`` of inp.data_path; ``groups`` are listed recursively;
    ``optional`` datasets ``{path: unit}`` are loaded where the file has them (older artefacts
    lack them)."""
    import h5py

    where = inp.data_path
    if not where.is_file():
        raise ArtefactError(f"{where}: data file of the {inp.stage} artefact not found (the stage's "
                            f"summary {inp.summary_path} lists it; re-run {inp.stage})")
    recorded = {f.get("path"): f.get("sha256") for f in inp.summary.get("files", []) if isinstance(f, dict)}
    if recorded.get(where.name) and recorded[where.name] != sha256_file(where):
        raise ArtefactError(f"{where}: sha256 differs from the one in {inp.summary_path} (the file was "
                            f"changed after the {inp.stage} run; re-run it)")
    try:
        with h5py.File(where, "r") as h5:
            for name, unit in wanted.items():
                if name not in h5 or not isinstance(h5[name], h5py.Dataset):
                    raise ArtefactError(f"{where}: dataset '{name}' missing (expected the {inp.stage} "
                                        f"layout of docs/artefacts.md)")
                _take(inp, h5[name], name, unit)
            for name, unit in (optional or {}).items():
                if name in h5 and isinstance(h5[name], h5py.Dataset):
                    _take(inp, h5[name], name, unit)
            for g in groups:
                if g not in h5 or not isinstance(h5[g], h5py.Group):
                    raise ArtefactError(f"{where}: group '{g}' missing (expected the {inp.stage} layout "
                                        f"of docs/artefacts.md)")
                inp.attrs[g] = dict(h5[g].attrs)
                for sub in h5[g]:
                    obj = h5[g][sub]
                    inp.attrs[f"{g}/{sub}"] = dict(obj.attrs)
                    if isinstance(obj, h5py.Group):
                        for ds in obj:
                            if isinstance(obj[ds], h5py.Dataset):
                                _take(inp, obj[ds], f"{g}/{sub}/{ds}", None)
            _same_lengths(inp, [n for n in wanted] + [n for n in (optional or {}) if n in inp.data])
            for g in groups:
                for sub in h5[g]:
                    _same_lengths(inp, [k for k in inp.data if k.startswith(f"{g}/{sub}/")])
            for name in list(wanted):
                parent = name.rsplit("/", 1)[0]
                if parent and parent in h5:
                    inp.attrs.setdefault(parent, dict(h5[parent].attrs))
    except OSError as exc:
        raise ArtefactError(f"{where}: cannot read HDF5 ({exc})") from None


def _take(inp: StageInput, ds, name: str, unit: str | None) -> None:
    if ds.dtype.kind not in "fiu" or ds.dtype.kind == "b":
        raise ArtefactError(f"{inp.data_path}: dataset '{name}' holds {ds.dtype} values, expected numbers "
                            f"(the {inp.stage} layout of docs/artefacts.md)")
    if ds.ndim != 1:
        raise ArtefactError(f"{inp.data_path}: dataset '{name}' has shape {ds.shape}, expected a 1-D series")
    arr = np.asarray(ds[()], dtype=float)
    if not np.all(np.isfinite(arr)):
        bad = int(np.argmax(~np.isfinite(arr)))
        raise ArtefactError(f"{inp.data_path}: dataset '{name}' holds a non-finite value ({arr[bad]}) at index {bad}")
    got = ds.attrs.get("unit")
    if isinstance(got, bytes):
        got = got.decode()
    if unit is not None and got is not None and str(got) not in _UNITS.get(unit, {unit}):
        raise ArtefactError(f"{inp.data_path}: dataset '{name}' is in '{got}', expected SI '{unit}'")
    inp.data[name] = arr


def read_stage(stage: str, path: Path, config_path: str | None) -> StageInput:
    path = _resolve(path, config_path)
    doc = read_artefact(path, stage_spec(stage).summary_schema)
    summary_path = path / "summary.json" if path.is_dir() else path
    inp = StageInput(stage, summary_path, doc, summary_path.parent / "data.h5")
    return inp


def _read_trace_json(inp: StageInput) -> None:
    """The density trace of a committed equilibrate artefact whose data.h5 was not committed
    (docs/results/md: the HDF5 file holds the trajectories and stays on the machine that ran it):
    its ``trace.json`` export (time [s], density [kg/m^3]). Marks ``inp.attrs['trace_source']``."""
    path = inp.summary_path.parent / "trace.json"
    try:
        doc = json.loads(path.read_text())
        units = doc.get("units", {})
        if units.get("time") != "s" or units.get("density") != "kg/m^3":
            raise ArtefactError(f"{path}: units {units!r}: expected time 's' and density 'kg/m^3'")
        t = np.asarray(doc["time"], dtype=float)
        rho = np.asarray(doc["density"], dtype=float)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ArtefactError(f"{path}: not a readable trace export ({type(exc).__name__}: {exc})") from None
    if t.shape != rho.shape or t.ndim != 1 or t.size == 0:
        raise ArtefactError(f"{path}: 'time' and 'density' must be one series each of the same length")
    inp.data["trace/time"], inp.data["trace/density"] = t, rho
    inp.data_path = path                      # the data file read: its sha256 goes into the fit's inputs
    inp.attrs["trace_source"] = {"file": str(path), "sha256": sha256_file(path)}


def read_inputs(cfg: FitConfig, config_path: str | None) -> dict[str, StageInput]:
    ins = {s: read_stage(s, getattr(cfg.inputs, s), config_path) for s in STAGES}
    eq = ins["equilibrate"]
    if not eq.data_path.is_file() and (eq.summary_path.parent / "trace.json").is_file():
        _read_trace_json(eq)
    else:
        _read_h5(eq, {"trace/time": "s", "trace/density": "kg/m^3"})
    _read_h5(ins["tensile"], {"average/strain": "1", "average/stress_xx": "Pa"}, groups=("seeds",))
    _read_h5(ins["bulk"], {"average/volumetric_strain": "1", "average/pressure": "Pa"}, groups=("seeds",))
    _read_h5(ins["conductivity"], {"profile/z": "m", "profile/temperature": "K"})
    e = cfg.expansion
    _read_h5(ins["expansion"], {f"series/{e.temperature}": "K", f"series/{e.length}": "m"},
             optional={f"series/{e.length}_error": "m"})
    res = ins["conductivity"].summary.get("results") or {}
    if "kappa_W_mK" not in res:
        raise ArtefactError(f"{ins['conductivity'].summary_path}: results lack 'kappa_W_mK' (or 'kappa' before "
                            f"schema version 3; conductivity layout of docs/artefacts.md)")
    for s in ("tensile", "bulk"):
        if not any(k.startswith("seeds/") for k in ins[s].data):
            raise ArtefactError(f"{ins[s].data_path}: no /seeds/seed_<k> datasets")
    if tensile_mode(ins["tensile"]) == "uniaxial_stress":
        _read_h5(ins["tensile"], {"average/strain": "1", "average/strain_lateral": "1"})
    return ins


#: the tension protocols (tensile artefact ``results.mode``); schema version 1 knew only the first
TENSILE_MODES = ("uniaxial_strain", "uniaxial_stress")


def tensile_mode(inp: StageInput) -> str:
    """The tension protocol of a tensile artefact: ``results.mode`` (schema version >= 2); a
    version-1 artefact is the paper's uniaxial strain (y, z held), the only mode it had."""
    version = inp.summary.get("schema_version")
    mode = (inp.summary.get("results") or {}).get("mode")
    if mode is None and version == 1:
        return "uniaxial_strain"
    if mode not in TENSILE_MODES:
        raise ArtefactError(f"{inp.summary_path}: results.mode {mode!r} is not one of {', '.join(TENSILE_MODES)} "
                            f"(tensile schema version {version})")
    return mode


def _short(h: str | None) -> str:
    return h[:12] if isinstance(h, str) else "none"


def provenance_check(ins: dict[str, StageInput], allow_mixed: bool) -> dict:
    """Whether every downstream MD input starts from the equilibrate input's state: the sha256 of
    the ``final.data`` each stage records in its summary ``inputs`` must equal the one the
    equilibrate artefact records for its own ``final.data``. Mixed inputs raise ArtefactError
    naming the stages and hashes unless ``allow_mixed`` (then the report says so)."""
    eq = ins["equilibrate"]
    files = {f.get("path"): f.get("sha256") for f in eq.summary.get("files", []) if isinstance(f, dict)}
    ref = files.get("final.data")
    where = "its summary's files"
    if ref is None and (eq.summary_path.parent / "final.data").is_file():
        ref, where = sha256_file(eq.summary_path.parent / "final.data"), "its final.data on disk"
    stages = {}
    for s in STAGES:
        if s == "equilibrate":
            continue
        recs = [r for r in ins[s].summary.get("inputs", []) or []
                if isinstance(r, dict) and str(r.get("path", "")).endswith("final.data")]
        got = recs[0].get("sha256") if recs else None
        stages[s] = {"final_data_sha256": got, "path": recs[0].get("path") if recs else None,
                     "same_state": ref is not None and got == ref}
    ok = ref is not None and all(v["same_state"] for v in stages.values())
    report = {"equilibrate_final_data_sha256": ref, "equilibrate_hash_from": where, "stages": stages,
              "consistent": ok, "allowed_mixed": bool(allow_mixed and not ok)}
    if not ok and not allow_mixed:
        bad = [f"{s} ({ins[s].summary_path}) started from final.data {_short(v['final_data_sha256'])}"
               + ("" if v["final_data_sha256"] else " (its summary records no final.data input)")
               for s, v in stages.items() if not v["same_state"]]
        head = (f"the MD inputs do not descend from one equilibrated state: the equilibrate input "
                f"{eq.summary_path} has final.data sha256 {_short(ref)}" if ref else
                f"the equilibrate input {eq.summary_path} records no final.data sha256")
        raise ArtefactError(f"{head}, but " + "; ".join(bad) + " (re-run those stages from this equilibrate "
                            "output, point inputs.<stage> at matching runs, or set allow_mixed_provenance: true)")
    return report


def _seed_series(inp: StageInput, xname: str, yname: str) -> list[tuple[str, np.ndarray, np.ndarray]]:
    names = sorted({k.split("/")[1] for k in inp.data if k.startswith("seeds/")},
                   key=lambda n: (len(n), n))
    out = []
    for n in names:
        x, y = inp.data.get(f"seeds/{n}/{xname}"), inp.data.get(f"seeds/{n}/{yname}")
        if x is None or y is None:
            raise ArtefactError(f"{inp.data_path}: seeds/{n} lacks '{xname}' or '{yname}'")
        out.append((n, x, y))
    return out


# -------------------------------------------------------------------------- fits
JACKKNIFE_BLOCKS = 10


def _fit_mask(x, window):
    return F.window_mask(x, window.lower, window.upper, window.trim_start, window.trim_end)


def _jackknife_slope_error(x, y, mask, degree) -> Optional[float]:
    """Block-jackknife standard error of the linear coefficient of a degree-``degree`` fit over
    the masked, time-ordered rows (MD stress rows are serially correlated, so the OLS error is
    too small); None with fewer than 2 rows per block."""
    xm, ym = np.asarray(x, float)[mask], np.asarray(y, float)[mask]
    if xm.size < 2 * JACKKNIFE_BLOCKS:
        return None
    return float(F.slope_block_jackknife(xm, ym, degree, JACKKNIFE_BLOCKS)[1][-2])


def _isotropic_cross_check(te: StageInput, seeds) -> Optional[dict]:
    """Isotropic Hooke's law over the three normal components of each seed of a uniaxial-stress
    run (``fitting.isotropic_elastic_fit``): a cross-check of E, nu and K; None where the data
    lack the lateral stresses or are too short."""
    fits = {}
    for n, x, _y in seeds:
        try:
            e = np.column_stack([x, te.data[f"seeds/{n}/strain_yy"], te.data[f"seeds/{n}/strain_zz"]])
            s = np.column_stack([te.data[f"seeds/{n}/stress_xx"], te.data[f"seeds/{n}/stress_yy"],
                                 te.data[f"seeds/{n}/stress_zz"]])
            t = te.data.get(f"seeds/{n}/time")
            lag = F.instrument_lag_rows(float(np.median(np.diff(t))) if t is not None and len(t) > 1 else None)
            fits[n] = {"ols": F.isotropic_elastic_fit(e, s, JACKKNIFE_BLOCKS),
                       "instrumental": F.isotropic_elastic_fit(e, s, JACKKNIFE_BLOCKS, lag=lag)}
        except (KeyError, F.FitInputError):
            continue
    return fits or None


def _fit(x, y, deg, window, min_points, what, key, sigma=None):
    mask = F.window_mask(x, window.lower, window.upper, window.trim_start, window.trim_end)
    try:
        return F.polyfit(np.asarray(x)[mask], np.asarray(y)[mask], deg, min_points=min_points, what=what,
                         sigma=None if sigma is None else np.asarray(sigma)[mask]), mask
    except F.FitInputError as exc:
        raise FitError(f"{exc} (config key '{key}.window' = {window.model_dump()}, '{key}.min_points' = "
                       f"{min_points}; widen the window or supply more data)") from None


def compute(cfg: FitConfig, ins: dict[str, StageInput]) -> dict:
    """All fits; raises FitError / ArtefactError on unusable data or unphysical results.

    With smoke inputs (reduced MD runs, ``results.smoke``), an unphysical modulus or Poisson
    ratio is not an error: the property is left out of the card and named in its flags
    (``omitted_<property>``), so the CI chain still yields a card a thermal scene can use.
    """
    out: dict = {}
    smoke = any(i.smoke for i in ins.values())
    omitted: dict[str, float] = {}
    out["omitted"] = omitted
    # density -------------------------------------------------------------
    eq = ins["equilibrate"]
    try:
        rho, rho_std, n_tail = F.tail_statistics(eq.data["trace/density"], cfg.density.tail_fraction)
    except F.FitInputError as exc:
        raise FitError(f"{eq.data_path}: {exc}") from None
    if rho <= 0:
        raise FitError(f"{eq.data_path}: mean density {rho:g} kg/m^3 over the tail is not positive")
    out["density"] = {"value": rho, "std": rho_std, "n_tail": n_tail,
                      "sem": rho_std / np.sqrt(n_tail)}
    # tensile --------------------------------------------------------------
    te = ins["tensile"]
    tw, tmin = cfg.tensile.window, cfg.tensile.min_points
    eps, sig = te.data["average/strain"], te.data["average/stress_xx"]
    tdeg = cfg.tensile.degree
    what = "quadratic" if tdeg == 2 else "linear"
    q, qmask = _fit(eps, sig, tdeg, tw, tmin, f"{te.data_path}: average sigma_xx(eps) {what} fit", "tensile")
    q = F.as_quadratic(q)
    lin, _ = _fit(eps, sig, 1, tw, tmin, f"{te.data_path}: average sigma_xx(eps) linear fit", "tensile")
    seeds = _seed_series(te, "strain", "stress_xx")
    seed_fits = [F.as_quadratic(_fit(x, y, tdeg, tw, tmin, f"{te.data_path}: seeds/{n} sigma_xx(eps) {what} fit",
                                     "tensile")[0]) for n, x, y in seeds]
    spread = F.seed_spread(seed_fits)
    unc = F.combined_uncertainty(q.stderr, spread, len(seed_fits))
    E0, sE0 = float(q.coef[1]), float(unc[1])
    sE0_ols, sE0_jk = sE0, _jackknife_slope_error(eps, sig, qmask, tdeg)
    if sE0_jk is not None:
        sE0 = max(sE0, sE0_jk)
    may_omit = set(cfg.omit_unphysical)
    if E0 <= 0 and (smoke or "youngs_modulus" in may_omit):
        omitted["youngs_modulus"] = E0
    elif E0 <= 0:
        raise FitError(f"{te.data_path}: the fitted modulus E0 = b = {E0:.4g} Pa is not positive "
                       f"(sigma = a eps^2 + b eps + c; the tensile data do not stiffen under tension)")
    out["tensile"] = {"mode": tensile_mode(te), "fit": q, "linear": lin, "mask": qmask, "seed_fits": seed_fits, "seed_names": [n for n, *_ in seeds],
                      "seeds": seeds, "spread": spread, "uncertainty": unc, "E0": E0, "E0_unc": sE0,
                      "E0_unc_ols_or_seeds": sE0_ols, "E0_unc_block_jackknife": sE0_jk}
    # bulk -------------------------------------------------------------------
    bu = ins["bulk"]
    bw, bmin = cfg.bulk.window, cfg.bulk.min_points
    ev, pr = bu.data["average/volumetric_strain"], bu.data["average/pressure"]
    bf, bmask = _fit(ev, -pr, 1, bw, bmin, f"{bu.data_path}: average p_r(dV/V) linear fit", "bulk")
    bseeds = _seed_series(bu, "volumetric_strain", "pressure")
    bseed_fits = [_fit(x, -y, 1, bw, bmin, f"{bu.data_path}: seeds/{n} p_r(dV/V) linear fit", "bulk")[0]
                  for n, x, y in bseeds]
    bspread = F.seed_spread(bseed_fits)
    bunc = F.combined_uncertainty(bf.stderr, bspread, len(bseed_fits))
    K, sK = float(bf.coef[0]), float(bunc[0])
    sK_jk = _jackknife_slope_error(ev, -pr, bmask, 1)
    if sK_jk is not None:
        sK = max(sK, sK_jk)
    if K <= 0 and (smoke or "bulk_modulus" in may_omit):
        omitted["bulk_modulus"] = K
    elif K <= 0:
        raise FitError(f"{bu.data_path}: the fitted bulk modulus K = {K:.4g} Pa is not positive "
                       f"(slope of p_r = -pressure against dV/V)")
    mode = out["tensile"]["mode"]
    consistency: dict = {"tensile_mode": mode}
    if mode == "uniaxial_stress":
        # nu directly: minus the slope of the lateral strain (eps_yy + eps_zz)/2 against eps_xx
        lat = te.data["average/strain_lateral"]
        nf, _ = _fit(eps, lat, 1, tw, tmin, f"{te.data_path}: average lateral strain(eps) linear fit", "tensile")
        nseed = []
        for n, x, _y in seeds:
            try:
                ly = 0.5 * (te.data[f"seeds/{n}/strain_yy"] + te.data[f"seeds/{n}/strain_zz"])
            except KeyError:
                raise ArtefactError(f"{te.data_path}: seeds/{n} lacks strain_yy/strain_zz (uniaxial_stress "
                                    f"layout, tensile schema version 2)") from None
            nseed.append(_fit(x, ly, 1, tw, tmin, f"{te.data_path}: seeds/{n} lateral strain fit", "tensile")[0])
        nspread = F.seed_spread(nseed)
        nunc = F.combined_uncertainty(nf.stderr, nspread, len(nseed))
        nu, snu = -float(nf.coef[0]), float(nunc[0])
        snu_jk = _jackknife_slope_error(eps, lat, _fit_mask(eps, tw), 1)
        if snu_jk is not None:
            snu = max(snu, snu_jk)
        out["tensile"].update({"nu_fit": nf, "nu_seed_fits": nseed, "nu_spread": nspread, "nu_unc": snu,
                               "nu_unc_block_jackknife": snu_jk})
        consistency["isotropic_fit_of_the_uniaxial_stress_run"] = _isotropic_cross_check(te, seeds)
        nu_what = "-d eps_lateral/d eps_xx of the uniaxial-stress run"
        if K > 0:
            e_k, se_k = F.youngs_from_bulk_and_poisson(K, nu, sK, snu)
            sig = float(np.hypot(sE0, se_k))
            consistency.update({
                "relation": "E = 3K(1 - 2 nu)", "youngs_modulus": E0, "youngs_modulus_from_K_nu": e_k,
                "youngs_modulus_from_K_nu_uncertainty": se_k, "relative_difference": (E0 - e_k) / E0 if E0 else None,
                "z_score": (E0 - e_k) / sig if sig > 0 else None,
                "consistent_within_2_sigma": bool(abs(E0 - e_k) <= 2 * sig) if sig > 0 else None,
                "poisson_ratio_from_E_K": F.poisson_ratio(E0, K, sE0, sK)[0]})
    else:
        nu, snu = F.poisson_ratio(E0, K, sE0, sK) if K != 0 else (float("nan"), float("nan"))
        nu_what = "(3K - E0)/(6K) with E0 the uniaxial-strain slope (C11)"
        if K > 0 and E0 > K:
            consistency.update({
                "relation": "uniaxial strain: the slope is C11 = K + 4G/3, not E (paper's protocol)",
                "C11": E0, "isotropic_from_C11_and_K": F.isotropic_from_c11_and_bulk(E0, K, sE0, sK)})
    if not (-1.0 < nu < 0.5) and (smoke or omitted or "poisson_ratio" in may_omit):
        omitted["poisson_ratio"] = nu
    elif not (-1.0 < nu < 0.5):
        raise FitError(f"E0 = {E0:.4g} Pa and K = {K:.4g} Pa: Poisson ratio {nu_what} = {nu:.4g} "
                       f"outside (-1, 0.5): the tensile and bulk fits are inconsistent")
    out["elastic_consistency"] = consistency
    out["bulk"] = {"fit": bf, "mask": bmask, "seed_fits": bseed_fits, "seeds": bseeds, "spread": bspread,
                   "uncertainty": bunc, "K": K, "K_unc": sK, "nu": nu, "nu_unc": snu}
    # conductivity -----------------------------------------------------------
    co = ins["conductivity"]
    res = co.summary["results"]
    # schema version >= 2: the standard error of the per-block kappa (kappa_sem) is the
    # uncertainty of the mean; version 1 had only the block spread kappa_std (read_artefact
    # maps the names of versions < 3 to the unit-suffixed ones)
    unc_key = "kappa_sem_W_mK" if res.get("kappa_sem_W_mK") is not None else "kappa_std_W_mK"
    try:
        kappa = float(res["kappa_W_mK"])
        kappa_std = float(res.get(unc_key)) if res.get(unc_key) is not None else None
    except (TypeError, ValueError):
        raise ArtefactError(f"{co.summary_path}: results.kappa_W_mK {res.get('kappa_W_mK')!r} or {unc_key} "
                            f"{res.get(unc_key)!r} is not a number") from None
    if not np.isfinite(kappa) or kappa <= 0:
        raise FitError(f"{co.summary_path}: conductivity kappa = {kappa!r} W/(m K) is not positive")
    out["conductivity"] = {"value": kappa, "std": kappa_std, "uncertainty_key": unc_key,
                           "blocks_used": res.get("kappa_blocks_used"),
                           "slab_temperature_difference": res.get("slab_temperature_difference_K"),
                           "npt": (res.get("npt") or {}).get("enabled"),
                           # a per-block kappa that still trends is a transient (the mean is then an upper bound)
                           "block_trend_significant": (res.get("kappa_block_trend") or {}).get("significant"),
                           "blocks_start_over_tau": (res.get("profile_relaxation") or {}).get("blocks_start_over_tau")}
    # expansion -------------------------------------------------------------
    ex = ins["expansion"]
    e = cfg.expansion
    T = ex.data[f"series/{e.temperature}"]
    L = ex.data[f"series/{e.length}"]
    T0 = e.reference_temperature
    if T0 is None:
        T0 = ex.attrs.get("series", {}).get("reference_temperature")
        if T0 is None:
            T0 = (ex.summary.get("results") or {}).get("reference_temperature_K")
        if T0 is None:
            raise ArtefactError(f"{ex.data_path}: no reference_temperature (attribute of /series or "
                                f"results.reference_temperature_K); set expansion.reference_temperature")
        T0 = float(np.asarray(T0).ravel()[0])
    sL = ex.data.get(f"series/{e.length}_error") if e.weighted else None
    if sL is not None and not (np.all(np.isfinite(sL)) and np.all(sL > 0)):
        raise FitError(f"{ex.data_path}: series/{e.length}_error holds non-positive or non-finite standard "
                       f"errors; set expansion.weighted: false to fit without them")
    lq, lmask = _fit(T, L, e.degree, e.window, e.min_points,
                     f"{ex.data_path}: L(T) {'quadratic' if e.degree == 2 else 'linear'} fit", "expansion", sigma=sL)
    lq = F.as_quadratic(lq)
    ll, _ = _fit(T, L, 1, e.window, e.min_points, f"{ex.data_path}: L(T) linear fit", "expansion", sigma=sL)
    if abs(e.alpha_temperature - T0) < 1e-9:
        raise FitError(f"expansion.alpha_temperature = {e.alpha_temperature} K equals T0: alpha needs T != T0")
    alpha = float(F.alpha_secant(lq.coef, e.alpha_temperature, T0))
    salpha = F.alpha_secant_uncertainty(lq.coef, lq.cov, e.alpha_temperature, T0)
    out["expansion"] = {"fit": lq, "linear": ll, "mask": lmask, "T0": float(T0), "alpha": alpha,
                        "alpha_unc": salpha, "T_alpha": e.alpha_temperature,
                        "T_range": [float(np.min(T[lmask])), float(np.max(T[lmask]))]}
    return out


# --------------------------------------------------------------------------- card
def _prop(key, value, unc, method, **extra):
    from mdsph.cards import PROPERTY_UNITS

    d = {"value": float(value), "unit": PROPERTY_UNITS[key],
         "uncertainty": None if unc is None else float(unc), "method": method}
    d.update(extra)
    return d


def _resid(fit: F.PolyFit, unit: str) -> dict:
    return {"rms": fit.rms_residual, "max_abs": fit.max_abs_residual, "n_points": fit.n, "unit": unit,
            "r2": fit.r2}


def build_card(cfg: FitConfig, ins: dict[str, StageInput], r: dict, config_path: str | None) -> dict:
    t, b, x = r["tensile"], r["bulk"], r["expansion"]
    q = t["fit"]
    smoke = any(i.smoke for i in ins.values())
    flags = ["smoke"] if smoke else []
    if (r.get("provenance_check") or {}).get("consistent") is False:
        flags.append("mixed_provenance")
    if t["mode"] == "uniaxial_strain":
        flags.append("youngs_modulus_is_C11")
    ec = r.get("elastic_consistency") or {}
    if ec.get("consistent_within_2_sigma") is False:
        flags.append("E_K_nu_inconsistent")
    eps_fit = q.x
    E_range = F.tangent_modulus(q.coef[0], q.coef[1], [eps_fit.min(), eps_fit.max()])
    if np.any(E_range <= 0):
        flags.append("tangent_modulus_nonpositive_in_window")
    if x["alpha"] < 0:
        flags.append("negative_thermal_expansion")
    sh = cfg.specific_heat
    tfit = "quadratic" if cfg.tensile.degree == 2 else "linear (a = 0)"
    lfit = "quadratic" if cfg.expansion.degree == 2 else "linear (a = 0)"
    props = {
        "density": _prop("density", r["density"]["value"], r["density"]["std"],
                         f"mean +- std of the equilibrate density over the last {cfg.density.tail_fraction:g} "
                         f"of the trace ({r['density']['n_tail']} samples)", standard_error=r["density"]["sem"]),
        "specific_heat": _prop("specific_heat", sh.value, sh.uncertainty, f"input: {sh.source}"),
        "conductivity": _prop("conductivity", r["conductivity"]["value"], r["conductivity"]["std"],
                              f"conductivity artefact results.kappa_W_mK +- {r['conductivity']['uncertainty_key']} "
                              f"(Mueller-Plathe rNEMD, paper Eq. with 2A; "
                              + ("standard error of the per-block kappa" if r["conductivity"]["uncertainty_key"]
                                 == "kappa_sem_W_mK" else "spread of the per-block kappa")
                              + f"; NPT before the exchange: {r['conductivity']['npt']})",
                              blocks_used=r["conductivity"]["blocks_used"],
                              slab_temperature_difference=r["conductivity"]["slab_temperature_difference"],
                              block_trend_significant=r["conductivity"]["block_trend_significant"],
                              blocks_start_over_tau=r["conductivity"]["blocks_start_over_tau"]),
        "youngs_modulus": _prop("youngs_modulus", t["E0"], t["E0_unc"],
                                (f"E0 = b of the {tfit} fit of the seed-averaged sigma_xx(eps) (eps -> 0 modulus) "
                                 "of the uniaxial-stress run (y, z barostatted): Young's modulus"
                                 if t["mode"] == "uniaxial_stress" else
                                 f"C11-derived: E0 = b of the {tfit} fit of the seed-averaged sigma_xx(eps) of the "
                                 "paper's uniaxial-strain run (y, z held): the constrained modulus C11, taken as E as "
                                 "in the paper (see elastic_consistency for the isotropic E from C11 and K)"),
                                tensile_mode=t["mode"],
                                fit_stderr=float(q.stderr[1]),
                                seed_spread=None if t["spread"] is None else float(t["spread"][1])),
        "bulk_modulus": _prop("bulk_modulus", b["K"], b["K_unc"],
                              "slope of the linear fit of p_r = -pressure against dV/V (seed average)",
                              fit_stderr=float(b["fit"].stderr[0]),
                              seed_spread=None if b["spread"] is None else float(b["spread"][0])),
        "poisson_ratio": _prop("poisson_ratio", b["nu"], b["nu_unc"],
                               ("-d eps_lateral/d eps_xx: minus the slope of the linear fit of the seed-averaged "
                                "lateral strain (eps_yy + eps_zz)/2 against eps_xx in the tensile window "
                                "(uniaxial stress); uncertainty as for the moduli"
                                if t["mode"] == "uniaxial_stress" else
                                "(3K - E0)/(6K) with the C11-derived E0 (paper), errors propagated")),
        "thermal_expansion": _prop("thermal_expansion", x["alpha"], x["alpha_unc"],
                                   f"alpha(T) = (L(T) - L(T0))/(L(T0)(T - T0)) of the {lfit} L(T) fit at "
                                   f"T = {x['T_alpha']:g} K, T0 = {x['T0']:g} K",
                                   temperature=x["T_alpha"], reference_temperature=x["T0"]),
    }
    why = "at smoke scale" if smoke else "(not resolved by these runs: fit.omit_unphysical)"
    for key, val in r.get("omitted", {}).items():
        props.pop(key, None)
        flags.append(f"omitted_{key}: fitted {val:.4g} is unphysical {why}")
    if "thermal_expansion" in props and x["alpha"] < 0 and (smoke or "thermal_expansion" in cfg.omit_unphysical):
        props.pop("thermal_expansion")
        flags.append(f"omitted_thermal_expansion: fitted {x['alpha']:.4g} 1/K is unphysical {why}")
    if "trace_source" in ins["equilibrate"].attrs:
        flags.append("density_from_trace_json: the equilibrate artefact's trace.json export (no data.h5)")
    sunc = t["uncertainty"]
    lq = x["fit"]
    doc = {
        "schema": "mdsph.material_card", "schema_version": SCHEMA_VERSIONS["mdsph.material_card"],
        "name": cfg.name,
        "description": cfg.description or ("material card fitted by `mdsph fit` from MD artefacts"
                                           + (" (SMOKE runs: numbers are not physical)" if smoke else "")),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "code_version": code_version(),
        "properties": props,
        "stress_strain": {"a": float(q.coef[0]), "b": float(q.coef[1]), "c": float(q.coef[2]), "unit": "Pa",
                          "form": "sigma = a*eps^2 + b*eps + c (tension positive, engineering strain)",
                          "tangent_modulus": "E(eps) = 2*a*eps + b; E0 = b",
                          "uncertainty": {k: float(v) for k, v in zip("abc", sunc)},
                          "fit_stderr": {k: float(v) for k, v in zip("abc", q.stderr)},
                          "seed_spread": None if t["spread"] is None else {k: float(v) for k, v in zip("abc", t["spread"])},
                          "n_seeds": len(t["seed_fits"]),
                          "strain_range": [float(eps_fit.min()), float(eps_fit.max())],
                          "linear": {"slope": float(t["linear"].coef[0]), "intercept": float(t["linear"].coef[1]),
                                     "unit": "Pa"}},
        "eos": {"form": "p_r = K*(rho/rho0 - 1)", "bulk_modulus": b["K"], "rho0": r["density"]["value"],
                "p0": b["fit"].coef[1], "unit": "Pa",
                "volumetric_strain_range": [float(b["fit"].x.min()), float(b["fit"].x.max())],
                "sign_convention": "p_r is the hydrostatic stress (tension positive) = -LAMMPS pressure; "
                                   "fit p_r = K dV/V + p0 (paper Eq. bmod)"},
        "thermal_expansion_fit": {"form": "L(T) = a*T^2 + b*T + c", "a": float(lq.coef[0]), "b": float(lq.coef[1]),
                                  "c": float(lq.coef[2]), "unit": {"a": "m/K^2", "b": "m/K", "c": "m"},
                                  "stderr": {k: float(v) for k, v in zip("abc", lq.stderr)},
                                  "length_dataset": cfg.expansion.length,
                                  "temperature_dataset": cfg.expansion.temperature,
                                  "reference_temperature": x["T0"], "alpha_temperature": x["T_alpha"],
                                  "alpha": x["alpha"], "alpha_uncertainty": x["alpha_unc"],
                                  "temperature_range": x["T_range"],
                                  "weighted": lq.sigma is not None,
                                  "chi2_per_dof": lq.chi2_per_dof,
                                  "points": {"temperature_K": [float(v) for v in lq.x],
                                             "length_m": [float(v) for v in lq.y],
                                             "length_error_m": None if lq.sigma is None else
                                             [float(v) for v in lq.sigma]},
                                  "linear": {"slope": float(x["linear"].coef[0]),
                                             "intercept": float(x["linear"].coef[1]), "unit": {"slope": "m/K",
                                                                                              "intercept": "m"}}},
        "elastic_consistency": r.get("elastic_consistency"),
        "fit_residuals": {**({"lateral_strain": _resid(t["nu_fit"], "1")} if t.get("nu_fit") is not None else {}),
                          "stress_strain": _resid(q, "Pa"), "stress_strain_linear": _resid(t["linear"], "Pa"),
                          "bulk": _resid(b["fit"], "Pa"), "thermal_expansion": _resid(lq, "m"),
                          "thermal_expansion_linear": _resid(x["linear"], "m")},
        "uncertainty_method": ("fit standard errors are OLS s^2 (X^T X)^-1; for tensile and bulk the quoted "
                               "uncertainty is max(fit stderr of the seed-averaged curve, std over per-seed "
                               "fits / sqrt(n_seeds)); density and kappa: std from the MD stage; nu, alpha: "
                               "first-order propagation"),
        "provenance": {"generator": "mdsph fit", "config_path": config_path,
                       "inputs": [ins[s].record() for s in STAGES],
                       "equilibrated_state": r.get("provenance_check")},
        "flags": flags,
    }
    check_card(doc, "card.json")
    return doc


# ---------------------------------------------------------------------- outputs
def write_data(path: Path, r: dict, ins: dict[str, StageInput]) -> None:
    import h5py

    def ds(g, name, data, unit):
        d = g.create_dataset(name, data=np.asarray(data, dtype=float))
        d.attrs["unit"] = unit

    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as h5:
            g = h5.create_group("density")
            ds(g, "time", ins["equilibrate"].data["trace/time"], "s")
            ds(g, "density", ins["equilibrate"].data["trace/density"], "kg/m^3")
            g.attrs.update({"mean": r["density"]["value"], "std": r["density"]["std"], "n_tail": r["density"]["n_tail"]})
            for key, xn, yn, xu, yu in (("tensile", "strain", "stress_xx", "1", "Pa"),
                                        ("bulk", "volumetric_strain", "p_r", "1", "Pa")):
                t = r[key]
                g = h5.create_group(key)
                inp = ins[key]
                xall = inp.data["average/strain" if key == "tensile" else "average/volumetric_strain"]
                yall = inp.data["average/stress_xx"] if key == "tensile" else -inp.data["average/pressure"]
                ds(g, xn, xall, xu)
                ds(g, yn, yall, yu)
                g.create_dataset("in_window", data=t["mask"].astype(np.int8))
                ds(g, "fit", t["fit"](xall), yu)
                ds(g, "residual", yall - t["fit"](xall), yu)
                g.attrs["coefficients"] = t["fit"].coef
                g.attrs["stderr"] = t["fit"].stderr
                g.attrs["uncertainty"] = t["uncertainty"]
                if key == "tensile":
                    ds(g, "fit_linear", t["linear"](xall), yu)
                    ds(g, "tangent_modulus", F.tangent_modulus(t["fit"].coef[0], t["fit"].coef[1], xall), "Pa")
                sg = g.create_group("seed_fits")
                ds(sg, "coefficients", np.stack([f.coef for f in t["seed_fits"]]), "Pa")
                sg.attrs["seeds"] = [str(n) for n, *_ in t["seeds"]]
            if r["tensile"].get("nu_fit") is not None:        # uniaxial stress: nu from the lateral strain
                t = r["tensile"]
                g = h5["tensile"]
                xall = ins["tensile"].data["average/strain"]
                lat = ins["tensile"].data["average/strain_lateral"]
                ds(g, "strain_lateral", lat, "1")
                ds(g, "strain_lateral_fit", t["nu_fit"](xall), "1")
                g.attrs["lateral_coefficients"] = t["nu_fit"].coef
                g.attrs["lateral_stderr"] = t["nu_fit"].stderr
                g.attrs["poisson_ratio"] = r["bulk"]["nu"]
            g = h5.create_group("expansion")
            x = r["expansion"]
            ds(g, "temperature", x["fit"].x, "K")
            ds(g, "length", x["fit"].y, "m")
            ds(g, "fit", x["fit"](x["fit"].x), "m")
            ds(g, "fit_linear", x["linear"](x["fit"].x), "m")
            ds(g, "residual", x["fit"].residuals, "m")
            ds(g, "alpha", F.alpha_secant(x["fit"].coef, x["fit"].x, x["T0"]), "1/K")
            g.attrs.update({"coefficients": x["fit"].coef, "stderr": x["fit"].stderr, "reference_temperature": x["T0"],
                            "alpha_temperature": x["T_alpha"], "alpha": x["alpha"]})
            g = h5.create_group("conductivity")
            ds(g, "z", ins["conductivity"].data["profile/z"], "m")
            ds(g, "temperature", ins["conductivity"].data["profile/temperature"], "K")
            g.attrs["kappa"] = r["conductivity"]["value"]


def compare_with_reference(props: dict, ref_path: Path) -> dict:
    """Each property of the fitted card against a reference card (the paper's table): the
    difference, the relative difference and the difference in units of the fitted uncertainty
    (z; null where the uncertainty is unknown or zero)."""
    from mdsph.cards import read_card_document

    doc = read_card_document(ref_path)
    ref = doc.get("properties", {})
    rows = {}
    for k, rec in props.items():
        if k not in ref:
            continue
        v, r = rec["value"], ref[k]["value"] if isinstance(ref[k], dict) else ref[k]
        u = rec.get("uncertainty")
        d = v - r
        rows[k] = {"value": v, "uncertainty": u, "reference": r, "difference": d,
                   "relative_difference": d / r if r else None,
                   "z": d / u if u else None}
    return {"reference_card": str(Path(ref_path).resolve()), "reference_name": doc.get("name"), "unit": "SI (as the properties)",
            "properties": rows}


def results_summary(r: dict, card: dict) -> dict:
    """The fit summary's results: each card property's value and uncertainty under a
    unit-suffixed key (``density_kg_m3``, ``density_uncertainty_kg_m3``, ...; the names of
    :data:`mdsph.artefacts.RESULT_RENAMES`)."""
    name = RESULT_RENAMES["mdsph.fit"][1]
    p = card["properties"]
    out = {name.get(k, k): p[k]["value"] for k in p}
    out.update({name.get(f"{k}_uncertainty", f"{k}_uncertainty"): p[k]["uncertainty"] for k in p})
    out[name["stress_strain"]] = {k: card["stress_strain"][k] for k in "abc"}
    out[name["alpha_temperature"]] = r["expansion"]["T_alpha"]
    out["tensile_mode"] = r["tensile"]["mode"]
    out["provenance_consistent"] = (r.get("provenance_check") or {}).get("consistent")
    out["elastic_consistency"] = card.get("elastic_consistency")
    out["flags"] = card["flags"]
    out["smoke"] = "smoke" in card["flags"]
    if card.get("comparison"):
        out["comparison"] = card["comparison"]
    return out


def run_fit(cfg: FitConfig, resolved: dict, out_dir: Path, config_path: str | None, quiet: bool, *,
            force: bool = False, resume: bool = True) -> dict:
    ins = read_inputs(cfg, config_path)        # all reads first
    prov = provenance_check(ins, cfg.allow_mixed_provenance)
    r = compute(cfg, ins)                      # all fits, all checks
    r["provenance_check"] = prov
    card = build_card(cfg, ins, r, config_path)
    if cfg.reference_card is not None:
        try:
            card["comparison"] = compare_with_reference(card["properties"], Path(cfg.reference_card))
        except ArtefactError as exc:
            raise ConfigError(f"{config_path}: key 'reference_card': {exc}") from None
    out_dir = Path(out_dir)
    files = []
    write_data(out_dir / "data.h5", r, ins)
    files.append(out_dir / "data.h5")
    if cfg.plots:
        from . import plots
        files.extend(plots.all_plots(out_dir / "plots", r, ins))
    atomic_write_json(out_dir / "card.json", card)
    files.append(out_dir / "card.json")
    inputs = []
    for s in STAGES:
        i = ins[s]
        inputs.append(input_record(i.summary_path, i.summary.get("schema"), i.summary.get("schema_version")))
        inputs.append(input_record(i.data_path, f"{i.summary.get('schema')}.data", i.summary.get("schema_version")))
    if not quiet and "smoke" in card["flags"]:
        from mdsph.progress import console
        console.print("[yellow]note[/]: inputs are smoke MD runs; the card is flagged 'smoke' (not physical)")
    return {"results": results_summary(r, card), "files": files, "inputs": inputs}
