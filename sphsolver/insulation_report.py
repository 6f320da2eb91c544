"""The paper's insulation study (Sec. 5) as a report: bare vs polyimide-insulated aluminium
plate, each against the 1D FDM reference, with the paper's figures (midline temperature;
temperature, thermal strain, fully constrained thermal stress -3 K alpha (T - T0) and the
mechanical von Mises stress fields at the initial particle positions, bare left / insulated
right) and the checks the paper states in words, each number named for what it is:

* ``constrained_thermal_stress`` = -3 K alpha (T - T0): the stress of a body whose thermal
  expansion is fully prevented (what the paper plots as "thermal stress"); it follows from the
  temperature alone, so its reference is the same expression of the FDM temperature;
* ``von_mises_stress`` / ``stress``: the stress the coupled (thermo-elastic-plastic) solver
  computes for the free plate.
"""
from __future__ import annotations

from pathlib import Path
import matplotlib

matplotlib.use("Agg")
matplotlib.rcParams["axes.formatter.useoffset"] = False   # no "+2.471e1" axis offsets
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from pydantic import Field, PositiveFloat  # noqa: E402

from mdsph.artefacts import atomic_path, atomic_write_text, input_record, read_artefact  # noqa: E402
from mdsph.config import InputPathField, StrictModel  # noqa: E402
from mdsph.errors import ArtefactError  # noqa: E402

from .compare import fdm_profile, max_midline_difference  # noqa: E402
from .output import open_trajectory, output_index, read_particle_fields, read_probe_field  # noqa: E402
from .plots import lattice_spacing  # noqa: E402


class InsulationReportConfig(StrictModel):
    name: str = "insulation_report"
    bare: Path = InputPathField(description="simulate run dir of the bare aluminium plate")
    insulated: Path = InputPathField(description="simulate run dir of the polyimide-insulated plate")
    fdm_bare: Path = InputPathField(description="fdm run dir, bare bar (the fine reference)")
    fdm_insulated: Path = InputPathField(description="fdm run dir, insulated bar (the fine reference)")
    probe: str = Field("midline", description="line probe along the plate's horizontal centre line")
    times: list[float] = Field(default_factory=lambda: [5.0, 10.0, 25.0, 50.0], description="report times [s]")
    interface_x: PositiveFloat = Field(0.05, description="polyimide/aluminium interface position [m]")
    interface_band: PositiveFloat = Field(0.01, description="aluminium within this distance of the interface [m]")
    right_band: PositiveFloat = Field(0.1, description="the right-end strip compared between the plates [m]")


def _frames(run_dir: Path) -> dict:
    fr = read_particle_fields(Path(run_dir) / "particles.h5",
                              ("temperature", "thermal_strain", "constrained_thermal_stress", "von_mises_stress",
                               "stress"))
    fr["spacing"] = lattice_spacing(fr["thermal_volume"], fr["body_id"], fr["x0"].shape[1]) \
        if fr.get("thermal_volume") is not None else None
    return fr


def _probe_field(run_dir: Path, probe: str, field: str, t: float):
    return read_probe_field(Path(run_dir) / "particles.h5", probe, field, t)


def _check_run(cfg: InsulationReportConfig, key: str, doc: dict) -> None:
    """The run given as ``key`` must be a coupled plate run with what the report reads."""
    run = Path(getattr(cfg, key))
    path = run / "particles.h5"
    where = f"key '{key}' ({run})"
    try:
        if "mechanical" not in doc["config"].get("physics", []):
            raise ArtefactError(f"{where}: is a thermal-only run; the report needs coupled (thermal + mechanical) "
                                f"runs of the plates")
        bodies = doc["config"]["bodies"]
        if not bodies or bodies[0].get("reference_temperature") is None and key == "bare":
            raise ArtefactError(f"{where}: its first body has no reference_temperature")
        with open_trajectory(path) as f:
            part = f["particles/all"]
            for name in ("temperature", "thermal_strain", "constrained_thermal_stress", "von_mises_stress",
                         "material_id", "initial_position"):
                if name not in part:
                    raise ArtefactError(f"{where}: {path} has no field '{name}'")
            grp = f.get(f"observables/probes/{cfg.probe}")
            if grp is None:
                have = sorted(f["observables/probes"].keys()) if "observables/probes" in f else []
                raise ArtefactError(f"{where}: has no probe '{cfg.probe}' (has: {', '.join(have) or 'none'}); "
                                    f"set 'probe'")
            times = part["temperature/time"][...]
            for t in cfg.times:
                output_index(times, t, f"{where}: {path}")
    except ArtefactError:
        raise
    except (OSError, KeyError, TypeError, ValueError, IndexError) as exc:
        raise ArtefactError(f"{where}: is not a run this report can read ({type(exc).__name__}: {exc})") from None


def make_report(cfg: InsulationReportConfig, out_dir: Path) -> dict:
    docs = {k: read_artefact(getattr(cfg, k), "mdsph.simulate") for k in ("bare", "insulated")}
    for k in ("fdm_bare", "fdm_insulated"):
        read_artefact(getattr(cfg, k), "mdsph.fdm")
    for k in ("bare", "insulated"):
        _check_run(cfg, k, docs[k])
    try:
        return _make_report(cfg, out_dir, docs)
    except ArtefactError:
        raise
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise ArtefactError(f"the runs given (bare {cfg.bare}, insulated {cfg.insulated}, fdm_bare {cfg.fdm_bare}, "
                            f"fdm_insulated {cfg.fdm_insulated}) do not fit the report "
                            f"({type(exc).__name__}: {exc}); give the runs of configs/reports/") from None


def _make_report(cfg: InsulationReportConfig, out_dir: Path, docs: dict) -> dict:
    bare, ins = _frames(cfg.bare), _frames(cfg.insulated)
    T0 = float(docs["bare"]["config"]["bodies"][0]["reference_temperature"])
    plots = out_dir / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    files = []
    res: dict = {"reference_temperature_K": T0}

    # 1. midline temperature SPH vs FDM
    dT = {"bare": max_midline_difference(cfg.bare, cfg.probe, cfg.fdm_bare, cfg.times),
          "insulated": max_midline_difference(cfg.insulated, cfg.probe, cfg.fdm_insulated, cfg.times)}
    res["midline_max_abs_dT_vs_fdm_K"] = {k: {str(t): v for t, v in d.items()} for k, d in dT.items()}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True, sharey=True)
    from .compare import probe_temperature
    for ax, key, fdm_dir in ((axes[0], "bare", cfg.fdm_bare), (axes[1], "insulated", cfg.fdm_insulated)):
        run_dir = getattr(cfg, key)
        for t, col in zip(cfg.times, plt.cm.plasma(np.linspace(0.1, 0.85, len(cfg.times)))):
            xs, Ts = probe_temperature(run_dir, cfg.probe, t)
            xf, Tf = fdm_profile(fdm_dir, t)
            order = np.argsort(xs)
            ax.plot(xs[order], Ts[order], "o", ms=2, color=col, label=f"TMC-SPH {t:g} s")
            ax.plot(xf, Tf, "-", lw=1, color=col, label=f"FDM {t:g} s")
        ax.set_title(f"{key} plate: midline temperature")
        ax.set_xlabel("x [m]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("T [K]")
    axes[1].legend(fontsize=7, ncol=2)
    p = plots / "midline_temperature_sph_vs_fdm.png"
    with atomic_path(p) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    files.append(p)

    # 2. field maps, bare left / insulated right, particles at initial positions, each drawn
    #    as a square of its own spacing (the coarse aluminium and the fine polyimide both fill)
    from .plots import LABELS, scatter_field
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    for field in ("temperature", "thermal_strain", "constrained_thermal_stress", "von_mises_stress"):
        if field not in bare or field not in ins:
            continue
        name, unit = LABELS.get(field, (field, ""))
        fig, axes = plt.subplots(len(cfg.times), 2, figsize=(12, 1.9 * len(cfg.times) + 1.2),
                                 constrained_layout=True, squeeze=False)
        vals = np.concatenate([bare[field].ravel(), ins[field].ravel()])
        norm = Normalize(float(np.min(vals)), float(np.max(vals)))
        fig.colorbar(ScalarMappable(norm=norm, cmap="inferno"), ax=axes, shrink=0.8, label=f"{name} [{unit}]")
        fig.suptitle(f"{name}: bare plate (left), insulated plate (right); particles at their initial positions",
                     fontsize=10)
        for r, t in enumerate(cfg.times):
            for c, (key, fr) in enumerate((("bare", bare), ("insulated", ins))):
                j_ = output_index(fr["time"], t, f"{getattr(cfg, key)}")
                ax = axes[r, c]
                scatter_field(ax, fr["x0"], fr[field][j_], fr["spacing"], cmap="inferno", norm=norm)
                ax.set_title(f"{key}, t = {t:g} s", fontsize=9)
                ax.set_xlabel("x [m]", fontsize=8)
                ax.set_ylabel("y [m]", fontsize=8)
                ax.tick_params(labelsize=7)
        p = plots / f"{field}_fields.png"
        with atomic_path(p) as tmp:
            fig.savefig(tmp, dpi=110, format="png")
        plt.close(fig)
        files.append(p)

    # 3. the paper's statements, measured at the last report time
    t_end = cfg.times[-1]
    jb, ji = output_index(bare["time"], t_end, str(cfg.bare)), output_index(ins["time"], t_end, str(cfg.insulated))
    x_b, x_i = bare["x0"][:, 0], ins["x0"][:, 0]
    mech_i = ins["mechanical"].astype(bool) if ins["mechanical"] is not None else np.ones_like(x_i, bool)
    band = mech_i & (x_i >= cfg.interface_x - 1e-12) & (x_i <= cfg.interface_x + cfg.interface_band)
    # 3 K alpha of the aluminium from the stored fields (constrained stress / thermal strain)
    strain_b = bare["thermal_strain"][jb]
    ok = np.abs(strain_b) > 1e-12
    three_k = float(np.median(-bare["constrained_thermal_stress"][jb][ok] / strain_b[ok])) if ok.any() else float("nan")
    with np.errstate(invalid="ignore", divide="ignore"):
        alpha = float(np.median(strain_b[ok] / (bare["temperature"][jb][ok] - T0))) if ok.any() else float("nan")
    xf, Tf = fdm_profile(cfg.fdm_insulated, t_end)
    fsel = (xf >= cfg.interface_x - 1e-12) & (xf <= cfg.interface_x + cfg.interface_band)
    sigma_fdm = float(np.max(np.abs(three_k * alpha * (Tf[fsel] - T0)))) if fsel.any() else float("nan")
    res["insulated_interface_band_max_abs_constrained_thermal_stress_Pa"] = \
        float(np.max(np.abs(ins["constrained_thermal_stress"][ji][band])))
    res["insulated_interface_band_fdm_constrained_thermal_stress_Pa"] = sigma_fdm
    res["insulated_interface_band_max_von_mises_stress_Pa"] = float(np.max(ins["von_mises_stress"][ji][band]))
    res["insulated_interface_band_max_abs_dT_K"] = float(np.max(np.abs(ins["temperature"][ji][band] - T0)))
    res["insulated_interface_band_fdm_max_abs_dT_K"] = float(np.max(np.abs(Tf[fsel] - T0))) if fsel.any() else None
    hot = x_b <= x_b.min() + 1e-12
    sigma_hot = float(np.mean(np.abs(bare["constrained_thermal_stress"][jb][hot])))
    mats = docs["bare"]["config"]["materials"]
    res["bare_hot_end_abs_constrained_thermal_stress_Pa"] = sigma_hot
    res["bare_hot_end_von_mises_stress_Pa"] = float(np.mean(bare["von_mises_stress"][jb][hot]))
    if "stress" in bare:
        res["bare_hot_end_mean_stress_Pa"] = float(np.mean(bare["stress"][jb][hot][:, :3].sum(axis=1) / 3.0))
    res["bare_hot_end_temperature_K"] = float(np.mean(bare["temperature"][jb][hot]))
    # right ends: along the midline probes, insulated interpolated onto the bare x
    right = {}
    for fld in ("constrained_thermal_stress", "von_mises_stress"):
        xb_p, sb = _probe_field(cfg.bare, cfg.probe, fld, t_end)
        xi_p, si = _probe_field(cfg.insulated, cfg.probe, fld, t_end)
        sel = xb_p >= xb_p.max() - cfg.right_band
        oi = np.argsort(xi_p)
        right[fld] = (float(np.max(np.abs(sb[sel] - np.interp(xb_p[sel], xi_p[oi], si[oi])))),
                      float(np.max(np.abs(sb[sel]))))
    diff, peak = right["constrained_thermal_stress"]
    res["right_end_max_constrained_thermal_stress_difference_Pa"] = diff
    res["right_end_max_abs_constrained_thermal_stress_Pa"] = peak
    res["right_end_max_von_mises_difference_Pa"], res["right_end_max_von_mises_stress_Pa"] = right["von_mises_stress"]
    res["_materials"] = list(mats)

    s_sph = res["insulated_interface_band_max_abs_constrained_thermal_stress_Pa"]
    holds = "holds" if sigma_fdm < 5e3 else "does not hold"
    lines = [f"# {cfg.name}: aluminium plate with and without superelastic-polyimide insulation", "",
             f"Runs: bare `{cfg.bare}`, insulated `{cfg.insulated}`; FDM references `{cfg.fdm_bare}`, "
             f"`{cfg.fdm_insulated}`. T0 = {T0:g} K.", "",
             "Two stresses, named for what they are: the **fully constrained thermal stress** "
             "-3·K·α·(T - T0) (K the bulk modulus, α the linear expansion coefficient; the stress if "
             "thermal expansion were fully prevented; the paper's \"thermal stress\"), a function of the "
             "temperature alone; and the **mechanical stress** the coupled solver computes for the free "
             "plate (von Mises, mean stress).", "",
             "## Midline temperature, TMC-SPH vs FDM (max abs difference, K)", "",
             "| plate | " + " | ".join(f"{t:g} s" for t in cfg.times) + " |",
             "|---|" + "---|" * len(cfg.times)]
    for key in ("bare", "insulated"):
        lines.append(f"| {key} | " + " | ".join(f"{dT[key][t]:.3g}" for t in cfg.times) + " |")
    lines += ["", "![midline](plots/midline_temperature_sph_vs_fdm.png)", "",
              f"## The paper's statements at t = {t_end:g} s", "",
              f"- insulated plate, aluminium within {cfg.interface_band * 1e3:g} mm of the interface: "
              f"max abs(fully constrained thermal stress) = {s_sph:.4g} Pa (TMC-SPH), {sigma_fdm:.4g} Pa from "
              f"the FDM temperature (the reference; max abs(T - T0) = "
              f"{res['insulated_interface_band_fdm_max_abs_dT_K']:.3g} K FDM, "
              f"{res['insulated_interface_band_max_abs_dT_K']:.3g} K TMC-SPH); mechanical von Mises stress there "
              f"{res['insulated_interface_band_max_von_mises_stress_Pa']:.4g} Pa. The paper's \"below 5 kPa "
              f"near the interface\" {holds} for the FDM reference of the stated problem.",
              f"- bare plate hot end (T = {res['bare_hot_end_temperature_K']:.4g} K): fully constrained thermal "
              f"stress {sigma_hot / 1e6:.4g} MPa in magnitude (the paper: about 480 MPa; T0 was chosen to give it, "
              f"docs/insulation.md, so this agrees by construction); the mechanical stress of the free plate "
              f"there: von Mises {res['bare_hot_end_von_mises_stress_Pa'] / 1e6:.4g} MPa"
              + (f", mean stress {res['bare_hot_end_mean_stress_Pa'] / 1e6:.4g} MPa"
                 if "bare_hot_end_mean_stress_Pa" in res else "") + ".",
              f"- right ends (last {cfg.right_band:g} m of the midline): max difference between the plates of "
              f"the fully constrained thermal stress {diff / 1e6:.4g} MPa (peak {peak / 1e6:.4g} MPa), of the "
              f"von Mises stress {res['right_end_max_von_mises_difference_Pa'] / 1e6:.4g} MPa (peak "
              f"{res['right_end_max_von_mises_stress_Pa'] / 1e6:.4g} MPa) (paper: identical)", "",
              "## Fields (particles at their initial positions; bare left, insulated right)", ""]
    for p in files[1:]:
        lines += [f"![{p.stem}](plots/{p.name})", ""]
    report = out_dir / "report.md"
    atomic_write_text(report, "\n".join(lines) + "\n")
    files.append(report)
    from mdsph.artefacts import SCHEMA_VERSIONS

    inputs = [input_record(Path(getattr(cfg, k)) / "summary.json", s, SCHEMA_VERSIONS[s])
              for k, s in (("bare", "mdsph.simulate"), ("insulated", "mdsph.simulate"),
                           ("fdm_bare", "mdsph.fdm"), ("fdm_insulated", "mdsph.fdm"))]
    res.pop("_materials")
    return {"results": res, "files": files, "inputs": inputs}
