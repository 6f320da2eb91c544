"""Quasi-static vs dynamic mechanics on a plate scene: midline deviations (of the reference's
peak) and cost, for a set of variants (docs/speed-accuracy.md).

    .venv/bin/python benchmarks/quasi_static_accuracy.py --config configs/sph/aluminium_plate.yaml \
        --dx 0.01 --end 2.0 --outputs 0.5 1.0 2.0 --out runs/bench/qs_accuracy \
        --reference "dynamic inertia 1" --variants "dynamic inertia 1e4" "quasi_static dT 2"

A variant is "dynamic inertia S [stepped]" (time.mechanics dynamic, numerics.inertia_scaling
S, numerics.heat_coupling stepped) or "quasi_static [dT X] [tol Y] [pred N] [ramp R] [path]"
(temperature_increment X, residual_tolerance Y, predictor_steps N, ramp_transits R, path:
return_mapping path; also sub N, check N, cfl C, shock N, frozen true|false); either
may add "dtf F" (time.dt_fraction F). Each runs as a whole ``mdsph simulate`` process (wall
time measured), or is reused when its directory holds a finished run with the same settings
(--rerun: always run).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sphsolver.compare_runs import probe_deviation  # noqa: E402

SHOWN = ("temperature", "constrained_thermal_stress", "von_mises_stress", "stress_xx", "stress_yy", "stress_zz",
         "displacement_x")


def settings(variant: str) -> list[str]:
    w = variant.split()
    common = []
    if "dtf" in w:        # the heat step, as a fraction of its limit (time.dt_fraction)
        common.append(f"time.dt_fraction={float(w[w.index('dtf') + 1])}")
    if w[0] == "dynamic":
        out = ["time.mechanics=dynamic"] + common
        if "inertia" in w:
            out.append(f"numerics.inertia_scaling={float(w[w.index('inertia') + 1])}")
        if "stepped" in w:   # the heat step's change applied at its end (numerics.heat_coupling)
            out.append("numerics.heat_coupling=stepped")
        return out
    if w[0] != "quasi_static":
        raise SystemExit(f"unknown variant {variant!r}")
    out = ["time.mechanics=quasi_static"] + common
    keys = {"dT": "temperature_increment", "tol": "residual_tolerance", "pred": "predictor_steps", "shock": "shock_transits", "ramp": "ramp_transits", "sub": "return_substeps", "check": "check_steps",
            "cfl": "cfl", "frozen": "frozen_correction"}
    for k, key in keys.items():
        if k in w:
            out.append(f"numerics.quasi_static.{key}={w[w.index(k) + 1]}")
    if "path" in w:       # the J2 return at every relaxation step (numerics.quasi_static.return_mapping)
        out.append("numerics.quasi_static.return_mapping=path")
    return out


def run(config: str, variant: str, out: Path, common: list[str], rerun: bool) -> dict:
    sets = common + settings(variant)
    tag = out / "settings.json"
    if not rerun and (out / "summary.json").exists() and tag.exists() and json.loads(tag.read_text()) == sets:
        return json.loads((out / "summary.json").read_text())["results"] | {"process_wall_s": json.loads(
            tag.with_name("wall.json").read_text())["wall_s"]}
    cmd = [str(ROOT / ".venv/bin/mdsph"), "simulate", config, "-o", str(out), "-q", "--force"]
    for s in sets:
        cmd += ["--set", s]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    tag.write_text(json.dumps(sets))
    tag.with_name("wall.json").write_text(json.dumps({"wall_s": wall}))
    return json.loads((out / "summary.json").read_text())["results"] | {"process_wall_s": wall}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="configs/sph/aluminium_plate.yaml")
    ap.add_argument("--dx", type=float, default=None)
    ap.add_argument("--end", type=float, default=None)
    ap.add_argument("--outputs", type=float, nargs="*", default=None)
    ap.add_argument("--out", default="runs/bench/qs_accuracy")
    ap.add_argument("--reference", default="dynamic inertia 1e4")
    ap.add_argument("--variants", nargs="+", default=["quasi_static"])
    ap.add_argument("--set", dest="extra", action="append", default=[])
    ap.add_argument("--rerun", action="store_true")
    ap.add_argument("--probe", default="midline")
    a = ap.parse_args()
    common = ["output_vtu=false", "analysis.field_snapshots=false", "checkpoint_interval_s=null"] + a.extra
    if a.dx:
        common.append(f"resolution.dx={a.dx}")
    if a.end:
        common.append(f"time.end={a.end}")
    if a.outputs is not None:
        common.append(f"time.outputs={json.dumps(a.outputs)}")
    out = Path(a.out)
    slug = lambda v: v.replace(" ", "_")  # noqa: E731
    ref = run(a.config, a.reference, out / slug(a.reference), common, a.rerun)
    rows = [(a.reference, ref, None)]
    for v in a.variants:
        res = run(a.config, v, out / slug(v), common, a.rerun)
        rows.append((v, res, probe_deviation(out / slug(v), out / slug(a.reference), a.probe)))
    head = "| variant | mechanical steps | macro-steps | process wall | " + " | ".join(SHOWN) + " |"
    print(f"reference: {a.reference}; deviation = max over the probe and outputs, % of the reference's peak")
    print(head)
    print("|" + "---|" * (4 + len(SHOWN)))
    for v, res, dev in rows:
        q = res.get("quasi_static") or {}
        cells = [f"{100 * dev[k]['relative_to_peak']:.2f}%" if dev and k in dev else "ref" for k in SHOWN]
        print(f"| {v} | {res['steps']:,} | {q.get('macro_steps', '-')} | {res['process_wall_s']:.1f} s | "
              + " | ".join(cells) + " |")
    if rows[1:]:
        peaks = {k: rows[1][2][k]["peak_ref"] for k in SHOWN if k in rows[1][2]}
        print("reference peaks: " + ", ".join(f"{k} {v:.3g}" for k, v in peaks.items()))


if __name__ == "__main__":
    main()
