"""The ``card-uncertainty`` report: a material card's uncertainties carried to the insulation
study's headline results (issue 14, item 6; docs/insulation.md).

The insulated plate's headline results are the midline temperature near the hot face and at the
polyimide/aluminium interface at the report times, and the constrained thermal stress
-3 K alpha (T - T0) at the hot end and on both sides of the interface. Along the midline the
plate is one-dimensional (insulated top and bottom, uniform ends), and the SPH solution follows
the refined 1D FDM reference there to <= 0.38 K (docs/insulation.md: at 5 s, less later), so
the temperature propagation uses the FDM bar (:mod:`sphsolver.fdm`), which costs a fraction of a second per solve instead of a
minute per SPH run. The stresses are closed-form in K, alpha and the temperature.

Two estimates, each a check of the other:

* **linear** (first-order, "measured sensitivities"): for every property ``p`` with a known
  standard uncertainty ``u_p``, the headline values at ``p +- u_p`` (others held); the
  contribution ``s_p = (y(p + u_p) - y(p - u_p)) / 2`` and ``u_y = sqrt(sum s_p^2)``
  (properties taken as independent); the half second difference ``(y+ + y- - 2 y0) / 2``
  shows how far from linear the response is over +- 1 u;
* **Monte Carlo**: ``samples`` cards drawn with every property normal around its value with its
  standard uncertainty (independent; a draw <= 0 is drawn again), the headline values'
  mean, standard deviation and 2.5/97.5 % quantiles. Its bar may use a coarser time step
  (``sample_dt``); the summary gives the centre value at both steps, so that discretisation
  error is visible beside the spread.

A property whose card gives no uncertainty (null) is held at its value and listed as such.
Units: SI throughout (m, s, K, Pa, kg/m^3, J/(kg K), W/(m K), 1/K).
"""
from __future__ import annotations

import copy
from pathlib import Path
from typing import Literal, Optional

import numpy as np
from pydantic import Field, PositiveFloat, field_validator

from mdsph.config import InputPathField, StrictModel, check_unique_names

THERMAL = ("density", "specific_heat", "conductivity")
ELASTIC = ("bulk_modulus", "thermal_expansion")
Property = Literal["density", "specific_heat", "conductivity", "bulk_modulus", "thermal_expansion"]


class CardEntry(StrictModel):
    label: str = Field(description="name of the card in tables and plots (e.g. md, paper)")
    card: Path = InputPathField(description="material card JSON (mdsph.material_card) for the sampled layer")


class CardUncertaintyConfig(StrictModel):
    name: str = "card_uncertainty"
    fdm: Path = InputPathField(description="FDM bar config (configs/fdm/*.yaml): layers, end temperatures, times")
    layer: str = Field("polyimide", description="the bar layer whose material card is sampled")
    cards: list[CardEntry] = Field(description="cards to compare; each replaces the layer's card")
    properties: list[Property] = Field(
        default_factory=lambda: list(THERMAL + ELASTIC),
        description="properties sampled (those with a null uncertainty in a card are held)")
    times: Optional[list[PositiveFloat]] = Field(None, description="report times [s] (default: the FDM config's outputs)")
    depths: list[PositiveFloat] = Field(default_factory=lambda: [0.0005, 0.001, 0.002],
                                        description="midline points [m] measured from the hot (x = 0) face")
    reference_temperature: Optional[PositiveFloat] = Field(
        None, description="T0 of the constrained thermal stress [K] (default: the bar's initial temperature)")
    samples: int = Field(200, ge=0, description="Monte Carlo cards per card (0: linear estimate only)")
    seed: int = Field(1, description="random seed of the Monte Carlo draws (reproducible)")
    sample_dt: Optional[PositiveFloat] = Field(None, description="time step of the Monte Carlo solves [s] (default: the FDM config's)")
    profile_length: PositiveFloat = Field(0.006, description="length of the plotted midline profile from the hot face [m]")

    @field_validator("cards")
    @classmethod
    def _labels(cls, v):
        if not v:
            raise ValueError("give at least one card")
        check_unique_names([c.label for c in v], "card labels")
        return v


# ------------------------------------------------------------------ numerics (no I/O)
def bulk_modulus_of(props: dict) -> float | None:
    """K [Pa] of a card's properties: its bulk_modulus, else E / (3 (1 - 2 nu)); None when the
    card has neither (e.g. an MD card whose moduli were not resolved: fit.omit_unphysical)."""
    if props.get("bulk_modulus") is not None:
        return float(props["bulk_modulus"])
    if props.get("youngs_modulus") is None or props.get("poisson_ratio") is None:
        return None
    return float(props["youngs_modulus"]) / (3.0 * (1.0 - 2.0 * float(props["poisson_ratio"])))


def constrained_thermal_stress(K: float, alpha: float, T, T0: float):
    """-3 K alpha (T - T0) [Pa]: the stress of fully prevented thermal expansion."""
    return -3.0 * K * alpha * (np.asarray(T, dtype=float) - T0)


def headline(x, times, temperature, depths, interface_x, t_hot, T0, layer_props, other_props) -> dict:
    """Headline values of one solve: ``{name: array over times}`` (temperatures K, stresses Pa)."""
    out = {}
    T = np.asarray(temperature)
    for d in depths:
        out[f"T_midline_{d * 1e3:g}mm_K"] = np.array([np.interp(d, x, Ti) for Ti in T])
    t_int = np.array([np.interp(interface_x, x, Ti) for Ti in T])
    out["T_interface_K"] = t_int
    out.update(headline_stresses(t_int, t_hot, T0, layer_props, other_props))
    return out


def headline_stresses(t_int, t_hot: float, T0: float, layer_props: dict, other_props: Optional[dict]) -> dict:
    """The constrained thermal stresses [Pa] at the hot end and on both sides of the interface,
    over the report times (``t_int``: the interface temperatures)."""
    t_int = np.asarray(t_int, dtype=float)
    K, a = layer_props.get("bulk_modulus"), layer_props.get("thermal_expansion")
    out = {}
    if K is not None and a is not None:     # a card without them has no stress rows for its layer
        out = {"stress_hot_end_Pa": np.full(t_int.shape, float(constrained_thermal_stress(K, a, t_hot, T0))),
               "stress_interface_layer_Pa": constrained_thermal_stress(K, a, t_int, T0)}
    if other_props is not None:
        out["stress_interface_other_Pa"] = constrained_thermal_stress(other_props["bulk_modulus"],
                                                                      other_props["thermal_expansion"], t_int, T0)
    return out


def draw_positive(rng: np.random.Generator, mean: float, sd: float, n: int) -> np.ndarray:
    """n normal draws around mean with standard deviation sd, each <= 0 drawn again."""
    out = rng.normal(mean, sd, n)
    for _ in range(1000):
        bad = out <= 0.0
        if not bad.any():
            return out
        out[bad] = rng.normal(mean, sd, int(bad.sum()))
    raise ValueError(f"cannot draw positive values around {mean} with sd {sd}")


# ------------------------------------------------------------------ driver
class _Bar:
    """The FDM bar of the config with one layer's properties replaceable."""

    def __init__(self, fdm_cfg, fdm_path: Path, layer: str):
        from .fdm_stage import resolve_layer_materials

        self.cfg = fdm_cfg
        names = [lay.name for lay in fdm_cfg.layers]
        if layer not in names:
            raise ValueError(f"layer {layer!r} is not in {fdm_path} (layers: {', '.join(names)})")
        self.index = names.index(layer)
        self.props, self.inputs = resolve_layer_materials(fdm_cfg, str(fdm_path))
        self.scaling = self.props[self.index]["mass_scaling"]

    def solve(self, layer_props: dict, times, dt: float):
        from . import fdm

        props = copy.deepcopy(self.props)
        p = props[self.index]
        p["density"] = layer_props["density"] * self.scaling
        p["conductivity"] = layer_props["conductivity"] * self.scaling
        p["specific_heat"] = layer_props["specific_heat"]
        grid = fdm.discretise_bar([lay.thickness for lay in self.cfg.layers], [q["density"] for q in props],
                                  [q["specific_heat"] for q in props], [q["conductivity"] for q in props],
                                  self.cfg.nodes)
        sol = fdm.solve_bar(grid, self.cfg.initial_temperature, self.cfg.left_temperature,
                            self.cfg.right_temperature, list(times), dt, self.cfg.time.scheme,
                            self.cfg.time.startup_steps)
        keep = [int(np.argmin(np.abs(sol.times - t))) for t in times]
        return grid.x, sol.temperature[keep]


def _card_values(path: Path, wanted) -> tuple[dict, dict, str]:
    from mdsph.cards import read_card, read_card_document

    doc = read_card_document(path)
    vals = read_card(path)
    props = {k: vals.get(k) for k in THERMAL + ("youngs_modulus", "poisson_ratio", "bulk_modulus",
                                               "thermal_expansion")}
    props["bulk_modulus"] = bulk_modulus_of(props)
    unc = {}
    for k in wanted:
        rec = doc.get("properties", {}).get(k) or {}
        u = rec.get("uncertainty")
        if k == "bulk_modulus" and "bulk_modulus" not in doc.get("properties", {}):
            u = None                       # derived from E and nu: held
        unc[k] = None if u is None else float(u)
    return props, unc, str(doc.get("name", path.stem))


def propagate_card(bar: _Bar, props: dict, unc: dict, cfg: CardUncertaintyConfig, times, T0: float,
                   interface_x: float, other: Optional[dict], rng: np.random.Generator, on_solve=None) -> dict:
    """Centre values, linear contributions and Monte Carlo statistics of one card."""
    dt = bar.cfg.time.dt
    profiles = []          # midline profiles over [0, profile_length] of the centre and the draws

    def evaluate(p: dict, step: float, keep_profile: bool = False) -> dict:
        if on_solve:
            on_solve()
        x, T = bar.solve(p, times, step)
        if keep_profile:
            sel = x <= cfg.profile_length + 1e-12
            profiles.append((x[sel], T[:, sel]))
        return headline(x, times, T, cfg.depths, interface_x, bar.cfg.left_temperature, T0, p, other)

    def restress(p: dict, like: dict) -> dict:
        """Headline values with the temperatures of ``like`` and the stresses of ``p`` (the
        temperatures do not depend on K or alpha: no solve)."""
        return dict(like, **headline_stresses(like["T_interface_K"], bar.cfg.left_temperature, T0, p, other))

    def needs_solve(keys) -> bool:
        return any(k in THERMAL for k in keys)

    centre = evaluate(props, dt, keep_profile=True)
    names = list(centre)
    linear = {}
    held = []
    no_stress = "stress_hot_end_Pa" not in centre     # the card lacks K or alpha: no layer stress rows
    for k in cfg.properties:
        u = unc.get(k)
        if u is None or u == 0.0 or (no_stress and k in ELASTIC):
            held.append(k)
            continue
        plus = dict(props, **{k: props[k] + u})
        yp = evaluate(plus, dt) if needs_solve([k]) else restress(plus, centre)
        if props[k] - u <= 0:
            # value - u is not a material (an unresolved property, e.g. alpha 3e-6 +- 2e-5): the
            # contribution is the one-sided difference y(value + u) - y(value), exact for the
            # stresses (linear in K and alpha); no curvature
            linear[k] = {"value": props[k], "uncertainty": u, "one_sided": True,
                         "contribution": {n: (yp[n] - centre[n]).tolist() for n in names}, "curvature": None}
            continue
        minus = dict(props, **{k: props[k] - u})
        ym = evaluate(minus, dt) if needs_solve([k]) else restress(minus, centre)
        linear[k] = {"value": props[k], "uncertainty": u, "one_sided": False,
                     "contribution": {n: ((yp[n] - ym[n]) / 2.0).tolist() for n in names},
                     "curvature": {n: ((yp[n] + ym[n] - 2.0 * centre[n]) / 2.0).tolist() for n in names}}
    u_lin = {n: np.sqrt(sum(np.asarray(linear[k]["contribution"][n]) ** 2 for k in linear)).tolist()
             if linear else [0.0] * len(times) for n in names}
    result = {"values": {k: props[k] for k in cfg.properties}, "uncertainties": {k: unc.get(k) for k in cfg.properties},
              "held": held, "layer_stresses": None if no_stress else True, "centre": {n: centre[n].tolist() for n in names}, "linear": linear,
              "linear_uncertainty": u_lin}
    sampled = [k for k in cfg.properties if k not in held]
    if cfg.samples > 0 and sampled:
        sdt = cfg.sample_dt or dt
        draws = {k: draw_positive(rng, props[k], unc[k], cfg.samples) for k in sampled}
        centre_s = evaluate(props, sdt) if sdt != dt else centre
        rows = {n: [] for n in names}
        thermal_sampled = needs_solve(sampled)
        for i in range(cfg.samples):
            p = dict(props, **{k: float(draws[k][i]) for k in sampled})
            y = evaluate(p, sdt, keep_profile=True) if thermal_sampled else restress(p, centre_s)
            for n in names:
                rows[n].append(y[n])
        stats = {}
        for n in names:
            a = np.asarray(rows[n])
            stats[n] = {"mean": a.mean(axis=0).tolist(), "std": a.std(axis=0, ddof=1).tolist(),
                        "p2.5": np.percentile(a, 2.5, axis=0).tolist(),
                        "p97.5": np.percentile(a, 97.5, axis=0).tolist()}
        result["monte_carlo"] = {"samples": cfg.samples, "seed": cfg.seed, "dt_s": sdt,
                                 "centre_at_sample_dt": {n: centre_s[n].tolist() for n in names},
                                 "statistics": stats}
    x, centre_profile = profiles[0]
    band = {"x": x.tolist(), "centre": centre_profile.tolist()}
    if len(profiles) > 2:              # the Monte Carlo draws' profiles: their 2.5/97.5 % band
        a = np.asarray([T for _, T in profiles[1:]])
        band["p2.5"] = np.percentile(a, 2.5, axis=0).tolist()
        band["p97.5"] = np.percentile(a, 97.5, axis=0).tolist()
    result["_profile_band"] = band
    return result


def _plot(path: Path, cards: dict, bands: dict, times) -> None:
    import matplotlib

    matplotlib.use("Agg")
    matplotlib.rcParams["axes.formatter.useoffset"] = False
    import matplotlib.pyplot as plt

    from mdsph.artefacts import atomic_path

    fig, axes = plt.subplots(1, len(times), figsize=(3.6 * len(times), 3.4), sharey=True, squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, t in enumerate(times):
        ax = axes[0, j]
        for c, (label, band) in enumerate(bands.items()):
            x = np.asarray(band["x"]) * 1e3
            col = colours[c % len(colours)]
            ax.plot(x, np.asarray(band["centre"])[j], color=col, label=label)
            if "p2.5" in band:
                ax.fill_between(x, np.asarray(band["p2.5"])[j], np.asarray(band["p97.5"])[j], color=col, alpha=0.25,
                                label=f"{label}: 95 % band")
        ax.set_title(f"t = {t:g} s")
        ax.set_xlabel("distance from the hot face x [mm]")
        if j == 0:
            ax.set_ylabel("midline temperature T [K]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Polyimide layer: midline temperature with the card's uncertainty (FDM)", fontsize=10)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=130, format="png")
    plt.close(fig)


def table_markdown(summary: dict) -> str:
    """The headline table: per card and time, value +- linear u (Monte Carlo std in brackets)."""
    lines = []
    names = None
    for label, res in summary["cards"].items():
        names = list(res["centre"])
        lines.append(f"### card `{label}` ({res['card_name']})\n")
        held = ", ".join(res["held"]) or "none"
        lines.append(f"Sampled: {', '.join(k for k in res['values'] if k not in res['held']) or 'none'}; "
                     f"held (no uncertainty in the card): {held}.\n")
        if res.get("layer_stresses") is None:
            lines.append("The card has no bulk modulus or thermal expansion (not resolved by its MD runs): no "
                         "stress rows for its layer; K and alpha are not sampled.\n")
        lines.append("| quantity | " + " | ".join(f"t = {t:g} s" for t in summary["times"]) + " |")
        lines.append("|---|" + "---|" * len(summary["times"]))
        for n in names:
            scale, unit = (1e-6, "MPa") if n.endswith("_Pa") else (1.0, "K")
            cells = []
            for i, _t in enumerate(summary["times"]):
                c = res["centre"][n][i] * scale
                u = res["linear_uncertainty"][n][i] * scale
                c, u = (0.0 if abs(c) < 1e-9 else c), (0.0 if abs(u) < 1e-9 else u)
                cell = f"{c:.4g} ± {u:.2g}"
                mc = res.get("monte_carlo")
                if mc:
                    sd = mc['statistics'][n]['std'][i] * scale
                    cell += f" ({0.0 if abs(sd) < 1e-9 else sd:.2g})"
                cells.append(cell)
            lines.append(f"| {n.rsplit('_', 1)[0]} [{unit}] | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def run_card_uncertainty(cfg: CardUncertaintyConfig, resolved, out_dir: Path, config_path: str, quiet: bool, *,
                         force: bool = False, resume: bool = True) -> dict:
    from mdsph.artefacts import atomic_write_json, atomic_write_text, input_record
    from mdsph.cards import read_card
    from mdsph.config import load_config
    from mdsph.errors import ConfigError
    from mdsph.progress import info

    from .fdm_config import FDMConfig

    fdm_cfg, _ = load_config(cfg.fdm, FDMConfig)
    try:
        bar = _Bar(fdm_cfg, Path(cfg.fdm), cfg.layer)
    except ValueError as exc:
        raise ConfigError(f"{config_path}: key 'layer': {exc}") from None
    times = sorted(cfg.times or fdm_cfg.time.outputs)
    edges = np.cumsum([0.0] + [lay.thickness for lay in fdm_cfg.layers])
    i = bar.index
    interface_x = float(edges[i + 1]) if i + 1 < len(fdm_cfg.layers) else float(edges[i])
    T0 = cfg.reference_temperature or fdm_cfg.initial_temperature
    other = None
    if i + 1 < len(fdm_cfg.layers) and fdm_cfg.layers[i + 1].material.card is not None:
        ocard = read_card(fdm_cfg.layers[i + 1].material.card)
        try:
            other = {"bulk_modulus": bulk_modulus_of(ocard), "thermal_expansion": float(ocard["thermal_expansion"])}
        except (KeyError, TypeError):
            other = None
    for d in cfg.depths:
        if d >= interface_x:
            raise ConfigError(f"{config_path}: key 'depths': {d} m is not inside the layer {cfg.layer!r} "
                              f"(0 < depth < {interface_x})")
    out_dir = Path(out_dir)
    summary = {"times": times, "interface_x": interface_x, "reference_temperature": T0,
               "fdm": {"nodes": fdm_cfg.nodes, "dt_s": fdm_cfg.time.dt, "scheme": fdm_cfg.time.scheme},
               "cards": {}}
    bands = {}
    inputs = [input_record(Path(cfg.fdm))] + bar.inputs
    n_solves = [0]
    for j, entry in enumerate(cfg.cards):
        try:
            props, unc, card_name = _card_values(Path(entry.card), cfg.properties)
        except Exception as exc:   # ArtefactError / missing keys: one clear message
            raise ConfigError(f"{config_path}: key 'cards.{j}.card': {exc}") from None
        inputs.append(input_record(Path(entry.card), "mdsph.material_card", 1))
        rng = np.random.default_rng([cfg.seed, j])
        try:
            res = propagate_card(bar, props, unc, cfg, times, T0, interface_x, other, rng,
                                 on_solve=lambda: n_solves.__setitem__(0, n_solves[0] + 1))
        except ValueError as exc:
            raise ConfigError(f"{config_path}: card {entry.label!r} ({entry.card}): {exc}") from None
        bands[entry.label] = res.pop("_profile_band")
        res["card"] = str(entry.card)
        res["card_name"] = card_name
        summary["cards"][entry.label] = res
        info(f"card-uncertainty: {entry.label}: {n_solves[0]} FDM solves so far", quiet)
    plot = out_dir / "plots" / "midline_temperature_band.png"
    _plot(plot, summary["cards"], bands, times)
    table = out_dir / "table.md"
    atomic_write_text(table, table_markdown(summary))
    atomic_write_json(out_dir / "profiles.json", bands)
    summary["fdm_solves"] = n_solves[0]
    return {"results": summary, "files": [plot, table, out_dir / "profiles.json"], "inputs": inputs}


__all__ = ["CardUncertaintyConfig", "run_card_uncertainty", "constrained_thermal_stress", "headline", "headline_stresses",
           "bulk_modulus_of", "draw_positive", "propagate_card", "table_markdown"]
