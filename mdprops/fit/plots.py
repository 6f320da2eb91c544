"""Figures of ``mdsph fit`` mirroring the paper's: sigma_xx(eps) per seed + average with
linear and quadratic fits; p_r(dV/V) with the linear fit; L(T) with linear and quadratic
fits; the conductivity profile; the density trace."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
matplotlib.rcParams["axes.formatter.useoffset"] = False   # no "+2.471e1" axis offsets
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mdsph.artefacts import atomic_path  # noqa: E402


def _save(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return path


def stress_strain(path: Path, r: dict, ins: dict) -> Path:
    t = r["tensile"]
    te = ins["tensile"]
    eps, sig = te.data["average/strain"], te.data["average/stress_xx"]
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for n, x, y in t["seeds"]:
        a0.plot(x, y / 1e9, lw=0.6, alpha=0.6, label=n)
    a0.plot(eps, sig / 1e9, "k-", lw=1.6, label="average")
    a0.set_title(r"$\sigma_{xx}(\epsilon)$ per seed and average")
    q, lin = t["fit"], t["linear"]
    a, b, c = q.coef
    a1.plot(eps, sig / 1e9, ".", ms=3, color="0.4", label="average")
    xs = np.linspace(np.min(eps), np.max(eps), 200)
    a1.plot(xs, lin(xs) / 1e9, "b--", label=f"linear: {lin.coef[0] / 1e9:.3g} eps + {lin.coef[1] / 1e9:.3g}")
    a1.plot(xs, q(xs) / 1e9, "r-", label=f"quadratic: {a / 1e9:.3g} eps^2 + {b / 1e9:.3g} eps + {c / 1e9:.3g}")
    a1.axvspan(q.x.min(), q.x.max(), color="y", alpha=0.08, label="fit window")
    a1.set_title("fits of the average (GPa)")
    for ax in (a0, a1):
        ax.set_xlabel(r"strain $\epsilon_{xx}$")
        ax.set_ylabel(r"$\sigma_{xx}$ [GPa]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return _save(fig, path)


def pressure_volume(path: Path, r: dict, ins: dict) -> Path:
    b = r["bulk"]
    bu = ins["bulk"]
    ev, pr = bu.data["average/volumetric_strain"], -bu.data["average/pressure"]
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for n, x, y in b["seeds"]:
        a0.plot(x, -y / 1e9, lw=0.6, alpha=0.6, label=n)
    a0.plot(ev, pr / 1e9, "k-", lw=1.6, label="average")
    a0.set_title(r"$p_r = -$pressure per seed and average")
    a1.plot(ev, pr / 1e9, ".", ms=3, color="0.4", label="average")
    a1.plot(b["fit"].x, b["fit"].y / 1e9, ".", ms=3, color="g", label="in fit window")
    xs = np.linspace(np.min(ev), np.max(ev), 100)
    a1.plot(xs, b["fit"](xs) / 1e9, "r-", label=f"K = {b['K'] / 1e9:.3g} GPa, p0 = {b['fit'].coef[1] / 1e9:.3g} GPa")
    a1.set_title("linear fit (except the endpoints)")
    for ax in (a0, a1):
        ax.set_xlabel(r"$\Delta V / V$")
        ax.set_ylabel(r"$p_r$ [GPa]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return _save(fig, path)


def length_temperature(path: Path, r: dict, ins: dict) -> Path:
    x = r["expansion"]
    q, lin = x["fit"], x["linear"]
    fig, ax = plt.subplots(figsize=(6.5, 4.2), constrained_layout=True)
    if q.sigma is not None:
        ax.errorbar(q.x, q.y * 1e10, yerr=q.sigma * 1e10, fmt="ko", ms=4, capsize=3, label="MD (+- standard error)")
    else:
        ax.plot(q.x, q.y * 1e10, "ko", ms=4, label="MD")
    ts = np.linspace(q.x.min(), q.x.max(), 200)
    ax.plot(ts, lin(ts) * 1e10, "b--", label="linear fit")
    if q.degree == 2:
        ax.plot(ts, q(ts) * 1e10, "r-", label="quadratic fit")
    ax.set_xlabel("T [K]")
    ax.set_ylabel(r"L [$\AA$]")
    ax.set_title(f"alpha({x['T_alpha']:g} K; T0 = {x['T0']:g} K) = {x['alpha']:.4g} +- {x['alpha_unc']:.2g} /K")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def conductivity_profile(path: Path, r: dict, ins: dict) -> Path:
    co = ins["conductivity"]
    fig, ax = plt.subplots(figsize=(6.5, 4.2), constrained_layout=True)
    ax.plot(co.data["profile/z"] * 1e10, co.data["profile/temperature"], "o-", ms=3)
    ax.set_xlabel(r"z [$\AA$]")
    ax.set_ylabel("T [K]")
    ax.set_title(f"time-averaged profile; kappa = {r['conductivity']['value']:.3g} W/(m K)")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def density(path: Path, r: dict, ins: dict) -> Path:
    eq = ins["equilibrate"]
    t, rho = eq.data["trace/time"], eq.data["trace/density"]
    fig, ax = plt.subplots(figsize=(6.5, 4.2), constrained_layout=True)
    ax.plot(t * 1e12, rho, lw=0.8)
    n = r["density"]["n_tail"]
    ax.axvspan(t[-n] * 1e12, t[-1] * 1e12, color="y", alpha=0.15, label="tail averaged")
    ax.axhline(r["density"]["value"], color="r", lw=1, label=f"{r['density']['value']:.1f} kg/m^3")
    ax.set_xlabel("t [ps]")
    ax.set_ylabel(r"$\rho$ [kg/m$^3$]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def all_plots(folder: Path, r: dict, ins: dict) -> list[Path]:
    folder = Path(folder)
    return [stress_strain(folder / "stress_strain.png", r, ins),
            pressure_volume(folder / "pressure_volume.png", r, ins),
            length_temperature(folder / "length_temperature.png", r, ins),
            conductivity_profile(folder / "conductivity_profile.png", r, ins),
            density(folder / "density.png", r, ins)]
