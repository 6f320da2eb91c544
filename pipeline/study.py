"""``mdsph study``: sweep config keys of a stage, run every point, tabulate and plot.

A study file (YAML, validated by :class:`StudyConfig`) names a ``stage``, a base ``config``
(relative to the study file), a ``sweep`` of dotted config keys (the ``--set`` paths) over
lists of values, the ``metrics`` (dotted paths into each point's ``summary.json``) and the
``plots``. Each point is the real stage run as a subprocess::

    <venv>/bin/mdsph STAGE CONFIG --set key=value ... --out <study out>/points/<k> --quiet

Outputs (into the study's ``--out``): ``points.csv``, ``points.md``, ``plots/*.png``,
``logs/<k>.txt`` (each point's stdout/stderr) and ``summary.json`` (schema ``mdsph.study``).
Re-running resumes: a point whose directory holds a complete summary whose config has the
same values at every overridden key is not rerun. A point that fails is recorded with its
error message; the study goes on.

The pure parts (grid expansion, metric look-up, tables) are free of I/O and tested directly.
"""
from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Literal, Optional, Union

from pydantic import Field, PositiveFloat, PositiveInt, field_validator, model_validator

from mdsph.config import InputPathField, SafeName, StrictModel, _parse_value, apply_override, read_yaml, validate
from mdsph.errors import ConfigError, MdsphError
from mdsph.stages import STUDY_STAGES as STAGES

_AGGREGATES = {"max": max, "min": min, "sum": sum, "mean": lambda v: sum(v) / len(v),
               "last": lambda v: v[-1], "first": lambda v: v[0]}


# ------------------------------------------------------------------------- config model
class Metric(StrictModel):
    name: str = Field(description="column name in the table")
    path: str = Field(description="dotted path into the point's summary.json (list indices as numbers, "
                                  "'*' for every element); prefix 'max:', 'min:', 'mean:', 'sum:', "
                                  "'first:' or 'last:' to aggregate a '*' list")
    scale: float = Field(1.0, description="multiply the value by this (unit change, e.g. 1e-9 for Pa -> GPa)")


class PlotSpec(StrictModel):
    x: str = Field(description="column on the x axis (a sweep key, a metric name, 'cost' or 'point_wall_s')")
    y: str = Field(description="column on the y axis")
    group: Optional[str] = Field(None, description="sweep key: one line per value of it")
    logx: bool = False
    logy: bool = False
    name: Optional[SafeName] = Field(None, description="file name (plots/<name>.png); default <y>_vs_<x>")
    title: Optional[str] = None


class StudyConfig(StrictModel):
    name: str = Field(description="study name (shown in logs and plot titles; the default output dir is runs/study/<study file name>)")
    description: str = ""
    stage: Literal[STAGES] = Field(description="the mdsph stage every point runs")
    config: Path = InputPathField(description="base config of that stage")
    fixed: dict[str, Any] = Field(default_factory=dict,
                                  description="overrides applied to every point: dotted key -> value")
    sweep: dict[str, list[Any]] = Field(description="dotted config key -> list of values")
    mode: Literal["grid", "zip"] = Field("grid", description="grid: every combination; zip: the lists move together")
    linked: list[list[str]] = Field(default_factory=list,
                                    description="groups of sweep keys that move together (same-length lists) inside a grid")
    metrics: list[Union[str, Metric]] = Field(min_length=1, description="columns read from each point's summary.json")
    cost: Union[str, Metric] = Field("wall_time_s", description="the cost column (default the stage's wall_time_s)")
    workers: PositiveInt = Field(1, description="points run concurrently (local process pool)")
    timeout_s: PositiveFloat = Field(3600.0, description="kill a point after this wall time [s]")
    plots: list[PlotSpec] = Field(default_factory=list)
    max_points: PositiveInt = Field(10_000, description="cost guard: largest number of points (refused above, exit 5)")

    @field_validator("sweep")
    @classmethod
    def _lists(cls, v):
        if not v:
            raise ValueError("needs at least one key -> list of values")
        for key, vals in v.items():
            if not vals:
                raise ValueError(f"'{key}': the list of values is empty")
        return v

    @model_validator(mode="after")
    def _shape(self):
        seen: set[str] = set()
        for group in self.linked:
            if len(group) < 2:
                raise ValueError(f"linked group {group}: needs at least two sweep keys")
            for key in group:
                if key not in self.sweep:
                    raise ValueError(f"linked group {group}: '{key}' is not a sweep key "
                                     f"(have: {', '.join(self.sweep)})")
                if key in seen:
                    raise ValueError(f"linked: '{key}' is in more than one group")
                seen.add(key)
            lengths = {len(self.sweep[k]) for k in group}
            if len(lengths) > 1:
                raise ValueError(f"linked group {group}: the lists have different lengths "
                                 f"{[len(self.sweep[k]) for k in group]}")
        if self.mode == "zip":
            lengths = {len(v) for v in self.sweep.values()}
            if len(lengths) > 1:
                raise ValueError(f"mode zip: every sweep list needs the same length, got "
                                 f"{ {k: len(v) for k, v in self.sweep.items()} }")
        clash = set(self.sweep) & set(self.fixed)
        if clash:
            raise ValueError(f"keys both swept and fixed: {', '.join(sorted(clash))}")
        names = [m.name for m in self.metric_specs()] + [self.cost_spec().name]
        columns = set(self.sweep) | set(names) | {"point_wall_s", "cost"}
        for p in self.plots:
            for axis in (p.x, p.y):
                if axis not in columns:
                    raise ValueError(f"plot {p.x!r} vs {p.y!r}: column {axis!r} is not a sweep key or "
                                     f"metric (have: {', '.join(sorted(columns))})")
            if p.group is not None and p.group not in self.sweep:
                raise ValueError(f"plot group {p.group!r} is not a sweep key (have: {', '.join(self.sweep)})")
        return self

    @field_validator("metrics", "cost")
    @classmethod
    def _paths(cls, v):
        for m in (v if isinstance(v, list) else [v]):
            parse_metric_path(m.path if isinstance(m, Metric) else m)
        return v

    def metric_specs(self) -> list[Metric]:
        return [m if isinstance(m, Metric) else Metric(name=m, path=m) for m in self.metrics]

    def cost_spec(self) -> Metric:
        c = self.cost
        return c if isinstance(c, Metric) else Metric(name=c, path=c)


# ------------------------------------------------------------------------- pure helpers
def format_value(v: Any) -> str:
    """A value as YAML text that ``--set`` parses back to the same value (floats keep a '.')."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return ".nan"
        if math.isinf(v):
            return ".inf" if v > 0 else "-.inf"
        text = repr(v)
        if "e" in text and "." not in text.split("e")[0]:
            mant, _, exp = text.partition("e")
            text = f"{mant}.0e{exp}"
        return text
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(format_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))}: {format_value(x)}" for k, x in v.items()) + "}"
    return json.dumps(str(v))


def count_points(sweep: dict[str, list], mode: str = "grid", linked: list[list[str]] = ()) -> int:
    """How many points :func:`expand_points` makes, without making them."""
    if mode == "zip":
        return max((len(v) for v in sweep.values()), default=0)
    group_of = {k: tuple(g) for g in linked for k in g}
    axes = []
    for k in sweep:
        g = group_of.get(k, (k,))
        if g not in axes:
            axes.append(g)
    return math.prod(len(sweep[a[0]]) for a in axes)


def expand_points(sweep: dict[str, list], mode: str = "grid", linked: list[list[str]] = ()) -> list[dict]:
    """Every point of the sweep as an ordered ``{key: value}`` dict.

    ``grid``: the Cartesian product over the independent keys, where each ``linked`` group
    counts as one key whose lists move together; ``zip``: every list moves together.
    The first key varies slowest.
    """
    keys = list(sweep)
    if mode == "zip":
        n = {len(v) for v in sweep.values()}
        if len(n) != 1:
            raise ValueError("zip needs lists of one length")
        return [{k: sweep[k][i] for k in keys} for i in range(n.pop())]
    group_of = {k: tuple(g) for g in linked for k in g}
    axes: list[tuple[str, ...]] = []
    for k in keys:
        g = group_of.get(k, (k,))
        if g not in axes:
            axes.append(g)
    choices = [[{k: sweep[k][i] for k in axis} for i in range(len(sweep[axis[0]]))] for axis in axes]
    points = []
    for combo in itertools.product(*choices):
        merged: dict = {}
        for part in combo:
            merged.update(part)
        points.append({k: merged[k] for k in keys})
    return points


def overrides_for(fixed: dict, point: dict) -> list[str]:
    return [f"{k}={format_value(v)}" for k, v in {**fixed, **point}.items()]


def parse_metric_path(path: str) -> tuple[str | None, list[str]]:
    agg = None
    if ":" in path:
        agg, _, path = path.partition(":")
        if agg not in _AGGREGATES:
            raise ValueError(f"metric {path!r}: unknown aggregate '{agg}:' (allowed: {', '.join(_AGGREGATES)})")
    parts = [p for p in path.split(".") if p]
    if not parts:
        raise ValueError("empty metric path")
    if agg is not None and "*" not in parts:
        raise ValueError(f"metric '{agg}:{path}': an aggregate needs a '*' in the path")
    return agg, parts


class MetricMissing(LookupError):
    pass


def _lookup(node: Any, parts: list[str], trail: str = "") -> Any:
    if not parts:
        return node
    head, rest = parts[0], parts[1:]
    here = f"{trail}.{head}" if trail else head
    if head == "*":
        items = node if isinstance(node, list) else list(node.values()) if isinstance(node, dict) else None
        if items is None:
            raise MetricMissing(f"'{trail}' is not a list or mapping")
        return [_lookup(x, rest, here) for x in items]
    if isinstance(node, list):
        try:
            return _lookup(node[int(head)], rest, here)
        except (ValueError, IndexError):
            raise MetricMissing(f"'{here}': no index {head} (list of {len(node)})") from None
    if isinstance(node, dict):
        if head not in node:
            raise MetricMissing(f"'{here}' not found")
        return _lookup(node[head], rest, here)
    raise MetricMissing(f"'{trail}' is a value, not a section")


def _num(v: Any) -> Any:
    """Numbers stored as strings by the JSON writer ('nan', 'inf') back to floats."""
    if isinstance(v, str) and v in ("nan", "inf", "-inf"):
        return float(v)
    return v


def extract_metric(summary: dict, path: str) -> Any:
    """The value at a metric path of a summary (raises :class:`MetricMissing`)."""
    agg, parts = parse_metric_path(path)
    value = _lookup(summary, parts)
    if agg is None:
        return _num(value)

    def flat(v):
        if isinstance(v, list):
            for x in v:
                yield from flat(x)
        else:
            yield _num(v)
    vals = [v for v in flat(value) if v is not None]
    if not vals:
        raise MetricMissing(f"{path}: no values")
    return _AGGREGATES[agg](vals)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return a == b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if math.isnan(a) and math.isnan(b):
            return True
        return a == b or abs(a - b) <= 1e-12 * max(abs(a), abs(b))
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return a == b or str(a) == str(b)


def overrides_match(config: dict, overrides: list[str]) -> bool:
    """Whether a resolved config holds the value of every ``key=value`` override."""
    for ov in overrides:
        key, _, raw = ov.partition("=")
        try:
            have = _lookup(config, [p for p in key.split(".") if p])
        except MetricMissing:
            return False
        if not _same(have, _parse_value(raw)):
            return False
    return True


def _fmt_cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, dict)):
        return json.dumps(v)
    return str(v)


def table_columns(cfg: StudyConfig) -> list[str]:
    cols = ["point", "status", *cfg.sweep]
    for m in cfg.metric_specs():
        if m.name not in cols:
            cols.append(m.name)
    if cfg.cost_spec().name not in cols:
        cols.append(cfg.cost_spec().name)
    return cols + ["point_wall_s", "error"]


def to_csv(rows: list[dict], columns: list[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow(["" if r.get(c) is None else (repr(r[c]) if isinstance(r[c], float)
                                                  else json.dumps(r[c]) if isinstance(r[c], (list, dict))
                                                  else r[c]) for c in columns])
    return buf.getvalue()


def to_markdown(rows: list[dict], columns: list[str]) -> str:
    show = [c for c in columns if c != "error" or any(r.get("error") for r in rows)]
    lines = ["| " + " | ".join(show) + " |", "|" + "---|" * len(show)]
    for r in rows:
        cells = [_fmt_cell(r.get(c)).replace("|", "\\|").replace("\n", " ") for c in show]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------- driver
def mdsph_executable() -> str:
    exe = Path(sys.executable).parent / "mdsph"
    if exe.exists():
        return str(exe)
    found = shutil.which("mdsph")
    if found is None:
        raise MdsphError("cannot find the 'mdsph' console script next to the Python interpreter or on PATH")
    return found


def _error_message(text: str) -> str:
    """The stage's one-line 'error:' message (or the last lines of its output)."""
    lines = [ln.rstrip() for ln in text.splitlines() if ln.strip()]
    for i, ln in enumerate(lines):
        if ln.lstrip().startswith("error:"):
            return " ".join(x.strip() for x in lines[i:])[:2000]
    return " ".join(lines[-5:])[:2000] or "no output"


def _readable(path: Path) -> Path:
    """Give a written table/plot the usual file mode (the atomic writer's temp file is 0600)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)
    return path


def run_point(task: dict) -> dict:
    """Run one point (module level so the process pool can pickle it)."""
    out = Path(task["out"])
    log = Path(task["log"])
    cmd = [task["exe"], task["stage"], task["config"], *sum((["--set", o] for o in task["overrides"]), []),
           "--out", str(out), "--quiet"]
    if task.get("force"):
        cmd.append("--force")
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=task["timeout_s"],
                              cwd=task["cwd"])
        rc, text = proc.returncode, proc.stdout + proc.stderr
    except subprocess.TimeoutExpired as exc:
        rc = -9
        text = f"error: point timed out after {task['timeout_s']:g} s (timeout_s)\n" + str(exc.stderr or "")
    except OSError as exc:
        rc, text = -1, f"error: cannot start {cmd[0]}: {exc}"
    wall = time.perf_counter() - t0
    log.parent.mkdir(parents=True, exist_ok=True)
    log.write_text("$ " + " ".join(cmd) + "\n" + text)
    return {"k": task["k"], "rc": rc, "wall": wall, "error": None if rc == 0 else _error_message(text)}


def _read_summary(out: Path) -> dict | None:
    try:
        doc = json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def point_is_done(out: Path, stage: str, config_path: str, overrides: list[str]) -> bool:
    doc = _read_summary(out)
    if doc is None or doc.get("status") != "complete" or doc.get("schema") != f"mdsph.{stage}":
        return False
    cp = doc.get("config_path")
    if cp is None or Path(cp).resolve() != Path(config_path).resolve():
        return False
    return overrides_match(doc.get("config") or {}, overrides)


def stage_model(stage: str):
    """The config model of a stage (for checking every point before anything runs)."""
    from .registry import config_model

    return config_model(stage)


def check_points(cfg: StudyConfig, study_path: Path, base: Path, points: list[dict]) -> None:
    """Apply every point's overrides to the base config and validate (no run yet)."""
    data = read_yaml(base)
    model = stage_model(cfg.stage)
    for k, point in enumerate(points):
        import copy
        d = copy.deepcopy(data)
        for ov in overrides_for(cfg.fixed, point):
            try:
                apply_override(d, ov, source=f"{study_path}: point {k}:")
            except ConfigError as exc:
                raise ConfigError(f"{exc} (base config {base})") from None
        try:
            validate(model, d, f"{base} (with the overrides of point {k}: {', '.join(overrides_for(cfg.fixed, point))})")
        except ConfigError as exc:
            raise ConfigError(f"{study_path}: point {k} of the sweep gives an invalid {cfg.stage} config:\n{exc}") from None


def make_plots(cfg: StudyConfig, rows: list[dict], out_dir: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cost_name = cfg.cost_spec().name
    files = []
    for p in cfg.plots:
        def col(r, c):
            v = r.get(cost_name if c == "cost" else c)
            return v if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) else None
        good = [r for r in rows if r["status"] in ("complete", "resumed") and col(r, p.x) is not None
                and col(r, p.y) is not None]
        groups: dict[Any, list] = {}
        for r in good:
            groups.setdefault(json.dumps(r.get(p.group)) if p.group else "", []).append(r)
        fig, ax = plt.subplots(figsize=(6.0, 4.2))
        for label, rs in groups.items():
            rs = sorted(rs, key=lambda r: col(r, p.x))
            ax.plot([col(r, p.x) for r in rs], [col(r, p.y) for r in rs], "o-",
                    label=f"{p.group} = {json.loads(label)}" if p.group else None)
        if p.logx:
            ax.set_xscale("log")
        if p.logy:
            ax.set_yscale("log")
        ax.set_xlabel(p.x)
        ax.set_ylabel(p.y)
        ax.set_title(p.title or f"{cfg.name}: {p.y} vs {p.x}", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        if p.group:
            ax.legend(fontsize=8)
        fig.tight_layout()
        name = p.name or f"{p.y}_vs_{p.x}"
        name = re.sub(r"[^A-Za-z0-9_.-]+", "_", name)
        path = out_dir / "plots" / f"{name}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        from mdsph.artefacts import atomic_path
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, format="png")
        plt.close(fig)
        files.append(_readable(path))
    return files


def run_study(cfg: StudyConfig, out_dir: Path, *, study_path: str, quiet: bool = False,
              force: bool = False) -> dict:
    """Run (or resume) every point; write the tables and plots. Returns the stage payload."""
    from mdsph.artefacts import atomic_write_text, input_record
    from mdsph.progress import info

    study_path_p = Path(study_path)
    base = cfg.config if cfg.config.is_absolute() else study_path_p.parent / cfg.config
    if not base.is_file():
        raise ConfigError(f"{study_path}: key 'config': got '{cfg.config}': base config {base} not found "
                          f"(paths are relative to the study file)")
    n_points = count_points(cfg.sweep, cfg.mode, cfg.linked)
    if n_points > cfg.max_points:
        from mdsph.errors import LimitError

        raise LimitError(f"{study_path}: key 'sweep': the {cfg.mode} has {n_points:.3g} points, above "
                         f"max_points = {cfg.max_points}; sweep fewer values or raise it with "
                         f"--set max_points={n_points}")
    points = expand_points(cfg.sweep, cfg.mode, cfg.linked)
    check_points(cfg, study_path_p, base, points)

    exe = mdsph_executable()
    base_abs = str(base.resolve())
    previous = {}  # point wall times of an earlier run of this study (kept for resumed points)
    prev_doc = _read_summary(out_dir)
    if prev_doc is not None and prev_doc.get("schema") == "mdsph.study":
        for r in (prev_doc.get("results") or {}).get("points", []):
            if isinstance(r, dict) and "point" in r:
                previous[r["point"]] = r
    tasks, rows = [], []
    for k, point in enumerate(points):
        ovs = overrides_for(cfg.fixed, point)
        pdir = out_dir / "points" / f"{k:03d}"
        done = not force and point_is_done(pdir, cfg.stage, base_abs, ovs)
        rows.append({"point": k, "status": "resumed" if done else "pending", **point,
                     "_overrides": ovs, "_dir": pdir})
        prev = previous.get(k)
        if done and prev is not None and prev.get("overrides") == ovs:
            rows[-1]["point_wall_s"] = prev.get("point_wall_s")
        if not done:
            # a complete run with other overrides in this slot is replaced
            stale = _read_summary(pdir)
            tasks.append({"k": k, "exe": exe, "stage": cfg.stage, "config": base_abs, "overrides": ovs,
                          "out": str(pdir), "log": str(out_dir / "logs" / f"{k:03d}.txt"),
                          "timeout_s": cfg.timeout_s, "cwd": os.getcwd(),
                          "force": force or (stale is not None and stale.get("status") == "complete")})
    info(f"study {cfg.name}: {len(points)} points, {len(points) - len(tasks)} already done, "
         f"{len(tasks)} to run ({cfg.workers} worker{'s' if cfg.workers > 1 else ''})", quiet)
    results = _map(tasks, cfg.workers, quiet, label=f"study {cfg.name}")
    by_k = {r["k"]: r for r in results}

    metrics = cfg.metric_specs() + [cfg.cost_spec()]
    for row in rows:
        res = by_k.get(row["point"])
        if res is not None:
            row["point_wall_s"] = round(res["wall"], 4)
            if res["rc"] != 0:
                row["status"], row["error"] = "failed", res["error"]
        doc = _read_summary(row["_dir"])
        if row["status"] != "failed":
            if doc is None or doc.get("status") != "complete":
                row["status"] = "failed"
                row["error"] = "the stage exited 0 but left no complete summary.json"
            elif row["status"] == "pending":
                row["status"] = "complete"
        if doc is not None and doc.get("status") == "complete" and row["status"] != "failed":
            missing = []
            for m in metrics:
                try:
                    val = extract_metric(doc, m.path)
                    if m.scale != 1.0 and isinstance(val, (int, float)) and not isinstance(val, bool):
                        val = val * m.scale
                    row[m.name] = val
                except MetricMissing as exc:
                    row[m.name] = None
                    missing.append(str(exc))
            if missing:
                row["error"] = "metric not in summary: " + "; ".join(missing)
        elif doc is not None and doc.get("status") == "unstable" and not row.get("error"):
            row["error"] = str(doc.get("results", {}).get("diagnostic"))

    columns = table_columns(cfg)
    public = [{c: r.get(c) for c in columns} for r in rows]
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path = _readable(atomic_write_text(out_dir / "points.csv", to_csv(public, columns)))
    md_path = _readable(atomic_write_text(out_dir / "points.md", to_markdown(public, columns)))
    plot_files = make_plots(cfg, public, out_dir)
    failed = [r for r in public if r["status"] == "failed"]
    for r in failed:
        info(f"[yellow]point {r['point']} failed[/]: {r['error']}", quiet)
    info(f"study {cfg.name}: {len(public) - len(failed)} of {len(public)} points complete; "
         f"table {md_path}", quiet)
    return {
        "results": {
            "stage": cfg.stage,
            "base_config": str(base),
            "n_points": len(public),
            "n_complete": sum(r["status"] == "complete" for r in public),
            "n_resumed": sum(r["status"] == "resumed" for r in public),
            "n_failed": len(failed),
            "columns": columns,
            "cost_column": cfg.cost_spec().name,
            "points": [{**r, "overrides": rr["_overrides"], "dir": str(rr["_dir"].relative_to(out_dir))}
                       for r, rr in zip(public, rows)],
        },
        "files": [csv_path, md_path, *plot_files],
        "inputs": [input_record(base)],
    }


def _map(tasks: list[dict], workers: int, quiet: bool, label: str) -> list[dict]:
    """Run the points: serially for one worker, else a local process pool (the MD executor)."""
    if not tasks:
        return []
    from mdprops.executor import map_tasks
    from mdprops.settings import RunSettings

    settings = RunSettings(threads=1, executor={"kind": "serial" if workers == 1 else "process",
                                                "workers": workers})
    return map_tasks(run_point, tasks, settings, label=label, quiet=quiet)
