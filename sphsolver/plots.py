"""Matplotlib figures of probe profiles against the analytical reference."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
matplotlib.rcParams["axes.formatter.useoffset"] = False   # no "+2.471e1" axis offsets
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mdsph.artefacts import atomic_path  # noqa: E402

from .plot_labels import LABELS  # noqa: E402,F401  (no matplotlib: the drivers read it too)


# PNG: fast zlib level (the figures are line plots: 1 costs ~10% more bytes, a fraction of the time)
PNG = {"dpi": 130, "format": "png", "pil_kwargs": {"compress_level": 1}}


def probe_profiles(path: Path, title: str, coord_label: str, s: np.ndarray, times: list[float],
                   values: list[np.ndarray], reference: list[np.ndarray] | None, field: str):
    # fixed margins instead of constrained layout: that layout engine drew every figure twice
    fig, ax = plt.subplots(figsize=(7, 4.2))
    fig.subplots_adjust(left=0.13, right=0.97, bottom=0.12, top=0.92)
    colours = plt.cm.viridis(np.linspace(0, 0.9, max(len(times), 1)))
    # one legend entry per time (its marker over its line): half the entries of one per curve,
    # and the legend is a quarter of a figure's drawing time
    handles = []
    for k, (v, col) in enumerate(zip(values, colours)):
        (dots,) = ax.plot(s, v, "o", ms=2.5, color=col)
        if reference is not None:
            (line,) = ax.plot(s, reference[k], "-", lw=1.0, color=col)
            handles.append((dots, line))
        else:
            handles.append(dots)
    name, unit = LABELS.get(field, (field, ""))
    ax.set_xlabel(coord_label)
    ax.set_ylabel(f"{name} [{unit}]")
    ax.set_title(title, fontsize=9, wrap=True)
    ax.grid(alpha=0.3)
    ax.legend(handles, [f"t = {t:g} s" for t in times], fontsize=7, title_fontsize=7,
              title="markers: SPH, lines: analytical" if reference is not None else "markers: SPH")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **PNG)
    plt.close(fig)


def marker_sizes(ax, x: np.ndarray, spacing: np.ndarray) -> np.ndarray:
    """Scatter marker areas [pt^2] that make each particle a square of its own spacing (so two
    lattices of different dx both fill the plane); call after the axes' limits and aspect are set."""
    fig = ax.figure
    fig.canvas.draw()
    bbox = ax.get_window_extent()
    x0, x1 = ax.get_xlim()
    pts_per_m = bbox.width / fig.dpi * 72.0 / max(abs(x1 - x0), 1e-300)
    return (np.asarray(spacing) * pts_per_m) ** 2


def lattice_spacing(volume: np.ndarray, body_id: np.ndarray, dim: int) -> np.ndarray:
    """Each particle's lattice spacing [m]: its body's largest cell volume^(1/dim) (edge and
    corner cells are fractions of a full one; drawing them smaller would leave gaps)."""
    volume, body_id = np.asarray(volume, dtype=float), np.asarray(body_id)
    out = np.empty_like(volume)
    for b in np.unique(body_id):
        sel = body_id == b
        out[sel] = volume[sel].max() ** (1.0 / dim)
    return out


def scatter_field(ax, x: np.ndarray, values: np.ndarray, spacing: np.ndarray | None, **kw):
    """Particles at ``x`` as squares of side ``spacing`` [m] coloured by ``values``."""
    pad = float(np.max(spacing)) if spacing is not None else 0.0
    ax.set_xlim(x[:, 0].min() - pad, x[:, 0].max() + pad)
    ax.set_ylim(x[:, 1].min() - pad, x[:, 1].max() + pad)
    ax.set_aspect("equal")
    size = 1.1 * marker_sizes(ax, x, spacing) if spacing is not None else 4.0   # 5% overlap: no seams
    return ax.scatter(x[:, 0], x[:, 1], c=values, s=size, marker="s", linewidths=0, **kw)


def field_snapshot(path: Path, x: np.ndarray, values: np.ndarray, title: str, field: str,
                   spacing: np.ndarray | None = None):
    fig, ax = plt.subplots(figsize=(7, 3.2), constrained_layout=True)
    name, unit = LABELS.get(field, (field, ""))
    if x.shape[1] == 1:
        ax.plot(x[:, 0], values, ".")
        ax.set_ylabel(f"{name} [{unit}]")
    else:
        sc = scatter_field(ax, x, values, spacing, cmap="inferno")
        fig.colorbar(sc, ax=ax, label=f"{name} [{unit}]")
        ax.set_ylabel("y [m]")
    ax.set_title(title, fontsize=9, wrap=True)
    ax.set_xlabel("x [m]")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **PNG)
    plt.close(fig)
