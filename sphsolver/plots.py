"""Matplotlib figures of probe profiles against the analytical reference."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mdsph.artefacts import atomic_path  # noqa: E402

LABELS = {
    "temperature": ("temperature", "K"),
    "thermal_stress": ("thermal stress $-3K\\alpha(T-T_0)$", "Pa"),
    "thermal_strain": ("thermal strain $\\alpha(T-T_0)$", "-"),
    "displacement": ("displacement $u_x$", "m"),
}


# PNG: fast zlib level (the figures are line plots: 1 costs ~10% more bytes, a fraction of the time)
PNG = {"dpi": 130, "format": "png", "pil_kwargs": {"compress_level": 1}}


def probe_profiles(path: Path, title: str, coord_label: str, s: np.ndarray, times: list[float],
                   values: list[np.ndarray], reference: list[np.ndarray] | None, field: str):
    # fixed margins instead of constrained layout: that layout engine drew every figure twice
    fig, ax = plt.subplots(figsize=(7, 4.2))
    fig.subplots_adjust(left=0.13, right=0.97, bottom=0.12, top=0.92)
    colours = plt.cm.viridis(np.linspace(0, 0.9, max(len(times), 1)))
    for t, v, col in zip(times, values, colours):
        ax.plot(s, v, "o", ms=2.5, color=col, label=f"SPH t = {t:g} s")
    if reference is not None:
        for t, r, col in zip(times, reference, colours):
            ax.plot(s, r, "-", lw=1.0, color=col, label=f"analytical t = {t:g} s")
    name, unit = LABELS.get(field, (field, ""))
    ax.set_xlabel(coord_label)
    ax.set_ylabel(f"{name} [{unit}]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **PNG)
    plt.close(fig)


def field_snapshot(path: Path, x: np.ndarray, values: np.ndarray, title: str, field: str):
    fig, ax = plt.subplots(figsize=(7, 3.2), constrained_layout=True)
    if x.shape[1] == 1:
        ax.plot(x[:, 0], values, ".")
    else:
        sc = ax.scatter(x[:, 0], x[:, 1], c=values, s=4, cmap="inferno", linewidths=0)
        name, unit = LABELS.get(field, (field, ""))
        fig.colorbar(sc, ax=ax, label=f"{name} [{unit}]")
        ax.set_aspect("equal")
    ax.set_title(title)
    ax.set_xlabel("x [m]")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **PNG)
    plt.close(fig)
