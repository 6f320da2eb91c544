"""The ``fdm`` stage: 1D finite-difference reference for layered bars with held end temperatures
(the paper's FDM of Sec. 5). Numerics in ``sphsolver/fdm.py``, config model in
``sphsolver/fdm_config.py``; this driver resolves materials, runs, writes ``data.h5`` and
``plots/temperature.png`` (the stage machinery writes ``summary.json``). See docs/fdm.md."""
from __future__ import annotations

import math
import time as _time
from pathlib import Path

from mdsph.config import resolve_input_path
from mdsph.progress import info

THERMAL_KEYS = ("density", "specific_heat", "conductivity")


def resolve_layer_materials(cfg, config_path: str) -> tuple[list[dict], list[dict]]:
    """Per layer ``{density, specific_heat, conductivity, source}`` after cards, inline
    overrides and mass scaling; plus input records of the cards read. ConfigError on defects."""
    from mdsph.artefacts import input_record
    from mdsph.cards import read_card
    from mdsph.errors import ArtefactError, ConfigError

    scaled = set(cfg.mass_scaling.layers) if cfg.mass_scaling.layers is not None else {layer.name for layer in cfg.layers}
    props, inputs = [], []
    for i, layer in enumerate(cfg.layers):
        mat = layer.material
        p: dict = {}
        source = "inline"
        if mat.card is not None:
            card = resolve_input_path(mat.card, config_path, key=f"layers.{i}.material.card")
            try:
                card_props = read_card(card)
            except ArtefactError as exc:
                raise ConfigError(f"{config_path}: key 'layers.{i}.material.card': {exc}") from None
            p.update({k: card_props[k] for k in THERMAL_KEYS if k in card_props})
            source = str(card)
            inputs.append(input_record(card, "mdsph.material_card", 1))
        for key in THERMAL_KEYS:
            v = getattr(mat, key)
            if v is not None:
                p[key] = float(v)
        for key in THERMAL_KEYS:
            v = p.get(key)
            if v is None:
                raise ConfigError(f"{config_path}: key 'layers.{i}.material.{key}': required but missing "
                                  f"(give it inline or in the card {source})")
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{config_path}: key 'layers.{i}.material.{key}': got {v!r} from {source}; "
                                  f"must be a positive number")
        f = cfg.mass_scaling.factor if layer.name in scaled else 1.0
        p["density"] *= f
        p["conductivity"] *= f
        p["mass_scaling"] = f
        p["source"] = source
        props.append(p)
    return props, inputs


def _plot(path: Path, x, times, temperature, cfg, edges):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from mdsph.artefacts import atomic_path

    fig, ax = plt.subplots(figsize=(7, 4.2), constrained_layout=True)
    shades = ["#f2f2f2", "#dde8f3"]
    for i, layer in enumerate(cfg.layers):
        ax.axvspan(edges[i], edges[i + 1], color=shades[i % 2], zorder=0)
        ax.text(0.5 * (edges[i] + edges[i + 1]), 0.02, layer.name, transform=ax.get_xaxis_transform(),
                ha="center", fontsize=7, color="0.35")
    colours = plt.cm.viridis(np.linspace(0, 0.9, max(len(times), 1)))
    for t, T, col in zip(times, temperature, colours):
        ax.plot(x, T, "-", lw=1.2, color=col, label=f"t = {t:g} s")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("temperature [K]")
    ax.set_title(f"{cfg.name}: FDM, {cfg.nodes} nodes, {cfg.time.scheme}, dt {cfg.time.dt:g} s")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=130, format="png")
    plt.close(fig)


def _check_cost(cfg, config_path: str) -> None:
    """Refuse (exit 5) node and step counts above cfg.limits before anything is allocated."""
    from mdsph.errors import LimitError

    lim = cfg.limits
    if cfg.nodes > lim.max_nodes:
        raise LimitError(f"{config_path}: key 'nodes': {cfg.nodes:.3g} nodes is above limits.max_nodes = "
                         f"{lim.max_nodes:.3g} (about {cfg.nodes * 80 / 1e9:.3g} GB); raise it with "
                         f"--set limits.max_nodes={cfg.nodes}")
    steps = cfg.time.end / cfg.time.dt
    if steps > lim.max_steps:
        raise LimitError(f"{config_path}: key 'time.dt': time.end / time.dt = {steps:.3g} steps is above "
                         f"limits.max_steps = {lim.max_steps:.3g}; raise it with --set limits.max_steps={steps:.3g}")
    if steps * cfg.nodes > lim.max_node_steps:
        raise LimitError(f"{config_path}: key 'nodes': {cfg.nodes} nodes x {steps:.3g} steps = "
                         f"{steps * cfg.nodes:.3g} node-steps is above limits.max_node_steps = "
                         f"{lim.max_node_steps:.3g}; raise it with --set limits.max_node_steps={steps * cfg.nodes:.3g}")


def run_fdm(cfg, resolved: dict, out_dir: Path, config_path: str, quiet: bool, *, force: bool = False,
            resume: bool = True) -> dict:
    """Stage driver: materials -> grid -> solve -> data.h5 + plot; returns run_stage's payload."""
    import h5py
    import numpy as np

    from mdsph.artefacts import atomic_path
    from mdsph.errors import StabilityLimitError
    from sphsolver import fdm

    _check_cost(cfg, config_path)
    props, inputs = resolve_layer_materials(cfg, config_path)
    grid = fdm.discretise_bar([layer.thickness for layer in cfg.layers], [p["density"] for p in props],
                              [p["specific_heat"] for p in props], [p["conductivity"] for p in props],
                              cfg.nodes)
    limit = fdm.explicit_stability_limit(grid)
    times = sorted(set(cfg.time.outputs) | {cfg.time.end})
    t0 = _time.perf_counter()
    try:
        sol = fdm.solve_bar(grid, cfg.initial_temperature, cfg.left_temperature, cfg.right_temperature,
                            times, cfg.time.dt, cfg.time.scheme, cfg.time.startup_steps)
    except fdm.ExplicitStepTooLarge as exc:
        raise StabilityLimitError(
            f"{config_path}: key 'time.dt': got {cfg.time.dt!r}: the explicit step {exc.dt:g} s is above the "
            f"stability limit {exc.limit:.6g} s of this bar ({cfg.nodes} nodes, dx {grid.dx:.6g} m); use "
            f"time.dt <= {exc.limit:.6g} or time.scheme crank_nicolson/backward_euler") from None
    solve_s = _time.perf_counter() - t0

    out_dir = Path(out_dir)
    h5 = out_dir / "data.h5"
    with atomic_path(h5) as tmp:
        with h5py.File(tmp, "w") as f:
            for name, data, unit in (("x", grid.x, "m"), ("time", sol.times, "s"),
                                     ("temperature", sol.temperature, "K"),
                                     ("material_id", grid.material_id, "1"),
                                     ("layer_edges", grid.edges, "m"),
                                     ("capacity", grid.capacity, "J/(m^2 K)"),
                                     ("conductance", grid.conductance, "W/(m^2 K)")):
                ds = f.create_dataset(name, data=data)
                ds.attrs["unit"] = unit
            f["temperature"].attrs["dims"] = "(time, node)"
            f["material_id"].attrs["layers"] = [layer.name for layer in cfg.layers]
            f["capacity"].attrs["meaning"] = "rho c integrated over each node's control volume"
            f["conductance"].attrs["meaning"] = "series conductance between nodes i and i+1"
            grp = f.create_group("layers")
            for key, unit in (("density", "kg/m^3"), ("specific_heat", "J/(kg K)"),
                              ("conductivity", "W/(m K)")):
                ds = grp.create_dataset(key, data=[p[key] for p in props])
                ds.attrs["unit"] = unit
            grp.attrs["names"] = [layer.name for layer in cfg.layers]
            grp.attrs["mass_scaling"] = [p["mass_scaling"] for p in props]
            par = f.create_group("parameters")
            for key, val in (("name", cfg.name), ("nodes", cfg.nodes), ("dx", grid.dx),
                             ("scheme", cfg.time.scheme), ("dt", cfg.time.dt),
                             ("initial_temperature", cfg.initial_temperature),
                             ("left_temperature", cfg.left_temperature),
                             ("right_temperature", cfg.right_temperature),
                             ("explicit_stability_limit", limit)):
                par.attrs[key] = val
    plot = out_dir / "plots" / "temperature.png"
    _plot(plot, grid.x, sol.times, sol.temperature, cfg, grid.edges)

    interfaces = [float(e) for e in grid.edges[1:-1]]
    per_time = []
    for t, T in zip(sol.times, sol.temperature):
        per_time.append({"time": float(t), "min": float(T.min()), "max": float(T.max()),
                         "interface_temperatures": [float(np.interp(e, grid.x, T)) for e in interfaces]})
    results = {
        "nodes": cfg.nodes, "dx": grid.dx, "length": grid.length, "interfaces": interfaces,
        "scheme": cfg.time.scheme, "dt": cfg.time.dt, "step_sizes": sol.step_sizes, "n_steps": sol.n_steps,
        "explicit_stability_limit_s": limit, "solve_wall_time_s": round(solve_s, 4),
        "layers": [{"name": layer.name, "thickness": layer.thickness, **{k: p[k] for k in THERMAL_KEYS},
                    "diffusivity": p["conductivity"] / (p["density"] * p["specific_heat"]),
                    "mass_scaling": p["mass_scaling"], "source": p["source"]}
                   for layer, p in zip(cfg.layers, props)],
        "outputs": per_time,
    }
    info(f"fdm: {cfg.nodes} nodes, {sol.n_steps} steps ({cfg.time.scheme}) in {solve_s:.2f} s", quiet)
    return {"results": results, "files": [h5, plot], "inputs": inputs}
