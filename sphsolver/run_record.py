"""The run record shared by the thermal and the coupled drivers: output and checkpoint
bookkeeping (:class:`SceneRun`), provenance of the cards read, the analytical reference of a
scene and its errors, and the probe plots. Neither driver imports the other."""
from __future__ import annotations

import time as _time
from pathlib import Path

import numpy as np

from mdsph.errors import ArtefactError
from mdsph.progress import info
from mdsph.safeio import ensure_subdir

from . import checkpoint as ckpt
from .analytical import slab_series, thermal_stress
from .output import STRESS_COMPONENTS, H5MDWriter, ResumeMismatch, VTUSeries, frame_times
from .particles import ParticleSet
from .scene import Scene


def reference_solution(scene: Scene, ps: ParticleSet, idx: np.ndarray, t: float) -> dict | None:
    ref = scene.analysis.reference
    if ref is None:
        return None
    axis = "xyz".index(ref.axis)
    mat = ps.materials[list(scene.materials).index(ref.material)]
    xs = ps.x[idx, axis] - ref.origin
    T = slab_series(xs, t, ref.length, ref.initial_temperature, ref.boundary_temperature, mat.diffusivity)
    out = {"temperature": T}
    K, alpha = mat.bulk_modulus, mat.get("thermal_expansion")
    if K is not None and alpha is not None:
        out["constrained_thermal_stress"] = thermal_stress(T, K, alpha, ps.T_ref[idx])
        out["thermal_strain"] = alpha * (T - ps.T_ref[idx])
    return out


def material_inputs(ps: ParticleSet) -> list[dict]:
    """Provenance of every material card the scene read (path as resolved, sha256)."""
    return [{"path": m.source, "sha256": m.card_sha256, "schema": "mdsph.material_card", "schema_version": 1}
            for m in ps.materials if m.card_sha256 is not None]


def seconds_since_process_start() -> float | None:
    """Seconds since this process was created (interpreter start, imports, numba loading)."""
    try:
        import psutil

        return round(_time.time() - psutil.Process().create_time(), 3)
    except Exception:  # pragma: no cover - psutil missing or unsupported platform
        return None


class SceneRun:
    """Output and checkpoint bookkeeping shared by the thermal and the coupled drivers."""

    def __init__(self, scene: Scene, ps: ParticleSet, out_dir: Path, parameters: dict, *,
                 resume: bool, quiet: bool, static: dict | None = None):
        self.scene, self.ps, self.out_dir, self.quiet = scene, ps, Path(out_dir), quiet
        self.digest = ckpt.scene_digest(scene)
        self.state = ckpt.load(self.out_dir, self.digest) if resume else None
        if not resume:
            ckpt.remove(self.out_dir)
        frames = self.state[0]["frames_written"] if self.state else None
        times = self.state[0]["frame_times"] if self.state else None
        lo, hi = ps.x.min(axis=0), ps.x.max(axis=0)
        self.static = dict(static or {})
        attrs = {"stress": {"components": np.array(STRESS_COMPONENTS[ps.dim], dtype="S2")}}
        try:
            self.h5 = H5MDWriter(self.out_dir / "particles.h5", ps.dim, ps.n, lo, hi, parameters,
                                 resume_frames=frames, element_attrs=attrs)
            self.h5.write_static(self.static)
        except ResumeMismatch as exc:
            # the journal does not hold what the checkpoint promises (frames lost with the disk's
            # cache, an earlier version's layout): start over; the integrators are
            # deterministic, so the result is the same
            info(f"[yellow]cannot resume[/] ({exc}); starting {scene.name} over", quiet)
            self.state, frames, times = None, None, None
            ckpt.remove(self.out_dir)
            self.h5 = H5MDWriter(self.out_dir / "particles.h5", ps.dim, ps.n, lo, hi, parameters,
                                 element_attrs=attrs)
            self.h5.write_static(self.static)
        self.vtu = VTUSeries(self.out_dir, scene.name, resume_times=times) if scene.output_vtu else None
        self.frame_times: list[float] = list(times or [])
        self.clock = ckpt.Clock(scene.checkpoint_interval_s)
        if self.state is not None:
            info(f"[yellow]resuming[/] {scene.name} from t = {self.state[0]['t']:.6g} s "
                 f"({frames} output frames kept)", quiet)

    @property
    def resumed(self) -> dict | None:
        return self.state[0] if self.state else None

    @property
    def resumed_arrays(self) -> dict | None:
        return self.state[1] if self.state else None

    def write_output(self, k: int, step: int, t: float, position: np.ndarray, fields: dict,
                     observables: dict | None = None):
        """Output ``k`` at integration step ``step``, time ``t`` [s]: the time-dependent fields
        (the static ones went in once, at the start); VTU points at the reference positions."""
        self.h5.write_frame(step, t, {"position": position, **fields})
        for name, (idx, s) in self.ps.probes.items():
            self.h5.write_probe(name, idx, s, step, t, fields)
        for path, val in (observables or {}).items():
            self.h5.write_series(f"observables/{path}", step, t, val)
        if self.vtu is not None:
            self.vtu.write(k, t, self.ps.x, {**{a: b for a, b in self.static.items()
                                                 if a not in ("position", "initial_position")}, **fields},
                           dim=self.ps.dim)
        self.h5.commit()                 # the frame's file is complete and in the journal
        self.frame_times.append(t)

    def checkpoint(self, meta: dict, arrays: dict, force: bool = False):
        if self.scene.checkpoint_interval_s is None:
            return
        if force or self.clock.due():
            self.h5.commit()
            ckpt.save(self.out_dir, {**meta, "scene_sha256": self.digest,
                                     "frames_written": len(self.frame_times),
                                     "frame_times": self.frame_times}, arrays)

    def close(self, ok: bool, interrupted: bool = False):
        """``ok``: publish particles.h5 (the checkpoint and the trajectory journal go only after
        the summary is written: :meth:`finish`). Interrupted with a checkpoint: keep the journal
        for the resume. Unstable: publish what was written (the last good outputs)."""
        has_checkpoint = (self.out_dir / ckpt.NAME).exists()
        resumable = interrupted and has_checkpoint
        self.h5.close(keep=True, publish=not resumable, keep_journal=ok and has_checkpoint)

    def finish(self):
        ckpt.remove(self.out_dir)          # first: a checkpoint never outlives the journal it counts
        self.h5.discard_journal()

    def verify(self, times: list[float]):
        """Before a run says complete: every output frame is in particles.h5 (and in the VTU
        series), with the scheduled times."""
        path = self.out_dir / "particles.h5"
        problems = []
        for name, (t, n_step, n_value) in frame_times(path).items():
            if n_value != len(times) or n_step != len(times) or len(t) != len(times) \
                    or not np.array_equal(t, np.asarray(times, dtype=float)):
                problems.append(f"{name}: {len(t)} frames at {t.tolist()[:8]}")
        if self.vtu is not None:
            missing = [e for _, e in self.vtu.entries if not (self.out_dir / e).is_file()]
            if len(self.vtu.entries) != len(times) or missing:
                problems.append(f"vtu: {len(self.vtu.entries)} entries, missing {missing[:3]}")
        if problems:
            raise ArtefactError(f"{path}: the finished run's outputs are incomplete ({'; '.join(problems[:3])}, "
                                f"expected {len(times)} frames at {times[:8]}); not marked complete -- "
                                f"rerun with --force")


def reference_errors(scene: Scene, ps: ParticleSet, hist: dict) -> dict:
    errors: dict[str, list] = {}
    if scene.analysis.reference is None:
        return errors
    for name, entries in hist.items():
        idx, _ = ps.probes[name]
        for t, fields in entries:
            if t <= 0:
                continue
            ref = reference_solution(scene, ps, idx, t)
            err = float(np.max(np.abs(fields["temperature"] - ref["temperature"])))
            errors.setdefault(name, []).append({"time": t, "max_abs_temperature_error_K": err})
    return errors


def make_plots(scene: Scene, ps: ParticleSet, probe_hist: dict, out_dir: Path) -> list[Path]:
    files = []
    pdir = ensure_subdir(out_dir, "plots")
    names = scene.analysis.plot_probes or list(ps.probes)
    for name in names:
        hist = [(t, f) for t, f in probe_hist.get(name, []) if t > 0]
        if not hist:
            continue
        idx, s = ps.probes[name]
        times = [t for t, _ in hist]
        for field in scene.analysis.plot_fields:
            if field not in hist[0][1]:
                continue
            vals = [f[field] for _, f in hist]
            ref = None
            if scene.analysis.reference is not None:
                refs = [reference_solution(scene, ps, idx, t) for t in times]
                if all(field in r for r in refs):
                    ref = [r[field] for r in refs]
            path = pdir / f"{name}_{field}.png"
            from . import plot_worker  # matplotlib only in the plotting worker (start-up time)
            from .plot_labels import LABELS

            label = LABELS.get(field, (field,))[0]
            plot_worker.draw("probe_profiles", path, f"{scene.name}: {label} along '{name}'",
                             f"distance along {name} [m]", s, times, vals, ref, field)
            files.append(path)
    return files
