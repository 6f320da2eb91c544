"""Synthetic MD-like artefacts from the paper's published fits, with seeded noise, written in
exactly the docs/artefacts.md layout (data.h5 + summary.json via mdsph.artefacts).

Used by the tests of ``fit`` (test-only: not shipped in the packages). The
paper's curves (Sec. 2)::

    sigma_xx = -66.7 eps^2 + 6.39 eps - 0.0128      GPa   (Eq. 5)
    p_r      = 3.8 dV/V - 0.0107                    GPa   (Eq. bmod; p_r = -LAMMPS pressure)
    L(T)     = 5.4910e-6 T^2 + 2.5e-3 T + 131.8     Angstrom
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mdsph.artefacts import RESULT_RENAMES, atomic_path, atomic_write_json, input_record, write_summary

GPA = 1e9
ANGSTROM = 1e-10


@dataclass
class Synthetic:
    seed: int = 12345
    smoke: bool = True
    # tensile: Eq. 5 in Pa
    stress_coef: tuple = (-66.7 * GPA, 6.39 * GPA, -0.0128 * GPA)
    n_seeds: int = 8
    tensile_points: int = 101
    max_strain: float = 0.05
    stress_noise: float = 20e6           # Pa, per seed per point
    tensile_mode: str = "uniaxial_strain"    # or uniaxial_stress: lateral strains -nu eps written too
    poisson: float = 0.5 * (1 - 6.39 / (3 * 3.8))   # nu with E = 3K(1 - 2nu) for the paper's E, K: 0.2197
    lateral_noise: float = 2e-5          # strain, per seed per point
    # bulk: Eq. bmod in Pa (p_r = K eps_v + p0)
    bulk_coef: tuple = (3.8 * GPA, -0.0107 * GPA)
    bulk_points: int = 101
    max_volumetric_strain: float = 0.025
    pressure_noise: float = 20e6         # Pa, per seed per point
    endpoint_points: int = 3             # points at each end carrying the endpoint artefact
    endpoint_bias: float = 0.05 * GPA    # p_r shifted by -bias (first points) / +bias (last points)
    # expansion: L(T) in m
    length_coef: tuple = (5.4910e-6 * ANGSTROM, 2.5e-3 * ANGSTROM, 131.8 * ANGSTROM)
    reference_temperature: float = 300.0
    temperatures: tuple = tuple(float(t) for t in range(310, 401, 10))
    temperature_noise: float = 0.3       # K, measured mean T around the target
    length_noise: float = 2e-13          # m (0.002 Angstrom)
    # per-point noise [m] instead of length_noise; also written as series/length_error (the
    # standard errors the expansion stage records since 2026-12-21); None: no error dataset
    length_errors: tuple | None = None
    # density / conductivity
    density: float = 1360.0
    density_noise: float = 5.0
    trace_points: int = 400
    kappa: float = 0.32
    kappa_std: float = 0.02
    extra_results: dict = field(default_factory=dict)
    # False: the summaries of the schema versions before the unit-suffixed results keys
    # (old names, old version numbers; mdsph.artefacts.RESULT_RENAMES), as committed artefacts have
    unit_suffixes: bool = True

    def stress(self, eps):
        return np.polyval(self.stress_coef, eps)

    def p_r(self, ev):
        return np.polyval(self.bulk_coef, ev)

    def length(self, T):
        return np.polyval(self.length_coef, T)


def _ds(g, name, data, unit):
    d = g.create_dataset(name, data=np.asarray(data, dtype=float))
    d.attrs["unit"] = unit
    return d


def _finish(out: Path, stage: str, syn: Synthetic, results: dict, inputs=(), files=()) -> Path:
    res = {"n_atoms": 3168 if syn.smoke else 202752, "timestep_s": 1e-16, "smoke": syn.smoke,
           "force_field": "synthetic (paper fits + noise)"}
    res.update(results)
    res.update(syn.extra_results.get(stage, {}))
    path = write_summary(out, schema=f"mdsph.{stage}", config={"synthetic": True, "seed": syn.seed},
                         config_path=None, inputs=list(inputs), results=res, wall_time_s=0.0,
                         files=[out / "data.h5", *files])
    spec = RESULT_RENAMES.get(f"mdsph.{stage}")
    if not syn.unit_suffixes and spec is not None:
        import json

        doc = json.loads(Path(path).read_text())
        old = {new: o for o, new in spec[1].items()}
        doc["results"] = {old.get(k, k): v for k, v in doc["results"].items()}
        doc["schema_version"] = spec[0] - 1
        atomic_write_json(path, doc)
    return out


def write_all(root: Path | str, syn: Synthetic | None = None) -> dict[str, Path]:
    """Write the five stage directories under ``root``; returns ``{stage: dir}``."""
    import h5py

    syn = syn or Synthetic()
    root = Path(root)
    rng = np.random.default_rng(syn.seed)
    dirs = {s: root / s for s in ("equilibrate", "tensile", "bulk", "conductivity", "expansion")}
    for d in dirs.values():
        d.mkdir(parents=True, exist_ok=True)

    # equilibrate -----------------------------------------------------------------
    n = syn.trace_points
    t = np.arange(n) * 1e-12
    rho = syn.density + (1100.0 - syn.density) * np.exp(-np.arange(n) / 20.0) + rng.normal(0, syn.density_noise, n)
    mass = 3168 * 1.0e-26
    vol = mass / rho
    with atomic_path(dirs["equilibrate"] / "data.h5") as tmp, h5py.File(tmp, "w") as h5:
        g = h5.create_group("trace")
        _ds(g, "step", np.arange(n) * 10000, "1")
        _ds(g, "time", t, "s")
        _ds(g, "temperature", 300 + rng.normal(0, 3, n), "K")
        _ds(g, "pressure", rng.normal(0, 1e7, n), "Pa")
        _ds(g, "density", rho, "kg/m^3")
        _ds(g, "volume", vol, "m^3")
        for ax in ("lx", "ly", "lz"):
            _ds(g, ax, np.cbrt(vol), "m")
        _ds(g, "segment", np.minimum(np.arange(n) // 100, 3), "1")
    tail = rho[-int(0.2 * n):]
    # the equilibrated state every downstream stage records as its input (fit's provenance check)
    final = dirs["equilibrate"] / "final.data"
    final.write_text(f"synthetic equilibrated state, seed {syn.seed}\n")
    _finish(dirs["equilibrate"], "equilibrate", syn,
            {"density_mean_kg_m3": float(tail.mean()), "density_std_kg_m3": float(tail.std(ddof=1)), "mass_kg": mass},
            files=[final])
    state = [input_record(dirs["equilibrate"] / "summary.json", "mdsph.equilibrate", 1), input_record(final)]

    # tensile -----------------------------------------------------------------------
    eps = np.linspace(0.0, syn.max_strain, syn.tensile_points)
    rate = 5e10
    stresses, laterals = [], []
    with atomic_path(dirs["tensile"] / "data.h5") as tmp, h5py.File(tmp, "w") as h5:
        for k in range(syn.n_seeds):
            s = syn.stress(eps) + rng.normal(0, syn.stress_noise, eps.size)
            stresses.append(s)
            g = h5.create_group(f"seeds/seed_{k}")
            g.attrs["seed"] = 1000 + k
            _ds(g, "strain", eps, "1")
            _ds(g, "stress_xx", s, "Pa")
            _ds(g, "time", eps / rate, "s")
            lat = []
            for ax in ("yy", "zz"):
                e_ax = (-syn.poisson * eps + rng.normal(0, syn.lateral_noise, eps.size)
                        if syn.tensile_mode == "uniaxial_stress" else np.zeros_like(eps))
                _ds(g, f"strain_{ax}", e_ax, "1")
                lat.append(e_ax)
            laterals.append(0.5 * (lat[0] + lat[1]))
        S = np.stack(stresses)
        g = h5.create_group("average")
        g.attrs["mode"] = syn.tensile_mode
        _ds(g, "strain", eps, "1")
        _ds(g, "stress_xx", S.mean(axis=0), "Pa")
        _ds(g, "stress_xx_std", S.std(axis=0, ddof=1) if syn.n_seeds > 1 else np.zeros_like(eps), "Pa")
        _ds(g, "strain_lateral", np.mean(laterals, axis=0), "1")
    _finish(dirs["tensile"], "tensile", syn,
            {"n_seeds": syn.n_seeds, "strain_rate_per_s": rate, "max_strain": syn.max_strain,
             "mode": syn.tensile_mode}, inputs=state)

    # bulk ----------------------------------------------------------------------------
    ev = np.linspace(0.0, syn.max_volumetric_strain, syn.bulk_points)
    bias = np.zeros_like(ev)
    m = syn.endpoint_points
    if m:
        bias[:m] = -syn.endpoint_bias
        bias[-m:] = syn.endpoint_bias
    pressures = []
    with atomic_path(dirs["bulk"] / "data.h5") as tmp, h5py.File(tmp, "w") as h5:
        for k in range(syn.n_seeds):
            p = -(syn.p_r(ev) + bias + rng.normal(0, syn.pressure_noise, ev.size))   # LAMMPS sign
            pressures.append(p)
            g = h5.create_group(f"seeds/seed_{k}")
            g.attrs["seed"] = 2000 + k
            _ds(g, "volumetric_strain", ev, "1")
            _ds(g, "pressure", p, "Pa")
            _ds(g, "time", ev / rate, "s")
        P = np.stack(pressures)
        g = h5.create_group("average")
        _ds(g, "volumetric_strain", ev, "1")
        _ds(g, "pressure", P.mean(axis=0), "Pa")
        _ds(g, "pressure_std", P.std(axis=0, ddof=1) if syn.n_seeds > 1 else np.zeros_like(ev), "Pa")
    _finish(dirs["bulk"], "bulk", syn, {"n_seeds": syn.n_seeds, "max_volumetric_strain": syn.max_volumetric_strain},
            inputs=state)

    # conductivity ----------------------------------------------------------------------
    lz, nchunk = 5e-9, 20
    z = (np.arange(nchunk) + 0.5) * lz / nchunk
    T = 300.0 + 50.0 * (1 - 4 * np.abs(z / lz - 0.5)) * -1.0 + rng.normal(0, 1.0, nchunk)
    area = 2.5e-17
    grad = 100.0 / (lz / 2)
    flux = syn.kappa * grad
    with atomic_path(dirs["conductivity"] / "data.h5") as tmp, h5py.File(tmp, "w") as h5:
        g = h5.create_group("profile")
        g.attrs["area"] = area
        g.attrs["lz"] = lz
        _ds(g, "z", z, "m")
        _ds(g, "temperature", T, "K")
        g = h5.create_group("exchange")
        te = np.linspace(0, 1e-10, 50)
        _ds(g, "time", te, "s")
        _ds(g, "cumulative_energy", flux * 2 * area * te, "J")
    _finish(dirs["conductivity"], "conductivity", syn,
            {"kappa_W_mK": syn.kappa, "kappa_std_W_mK": syn.kappa_std, "heat_flux_W_m2": flux,
             "temperature_gradient_K_per_m": grad},
            inputs=state)

    # expansion -------------------------------------------------------------------------
    tt = np.asarray(syn.temperatures, dtype=float)
    tm = tt + rng.normal(0, syn.temperature_noise, tt.size)
    sL = np.full(tt.size, syn.length_noise) if syn.length_errors is None else np.asarray(syn.length_errors, float)
    L = syn.length(tm) + rng.normal(0, 1, tt.size) * sL
    with atomic_path(dirs["expansion"] / "data.h5") as tmp, h5py.File(tmp, "w") as h5:
        g = h5.create_group("series")
        g.attrs["reference_temperature"] = syn.reference_temperature
        _ds(g, "target_temperature", tt, "K")
        _ds(g, "temperature", tm, "K")
        for name in ("length", "length_x", "length_y", "length_z"):
            _ds(g, name, L, "m")
            if syn.length_errors is not None:
                _ds(g, f"{name}_error", sL, "m")
    _finish(dirs["expansion"], "expansion", syn,
            {"reference_temperature_K": syn.reference_temperature, "n_points": int(tt.size)}, inputs=state)
    return dirs


def fit_config_text(dirs: dict[str, Path], **top) -> str:
    """A fit YAML reading ``dirs``; ``top`` adds top-level keys (dicts allowed)."""
    import yaml

    doc = {"name": "synthetic_polyimide", "inputs": {k: str(v) for k, v in dirs.items()}}
    doc.update(top)
    return yaml.safe_dump(doc, sort_keys=False)
