"""Up-front cost guards of ``simulate`` (issue 13): particle count, memory and output size are
estimated from the config alone (before any array is allocated), the step count as soon as the
time step is known (before the first step). Above a limit of ``limits.*`` the run is refused
with :class:`~mdsph.errors.LimitError` (exit 5) and a message that gives the estimate and the
key that raises the limit. The defaults are documented in docs/reliability.md.
"""
from __future__ import annotations

import math

from mdsph.errors import LimitError

#: bytes per particle and neighbour slot of the neighbour lists and pair coefficients
_BYTES_PER_SLOT = 40
#: bytes per particle of the per-particle arrays (thermal run; x3 for mechanics)
_BYTES_PER_PARTICLE = 400


def _axis_count(lo: float, hi: float, dx: float) -> int:
    return int(math.floor((hi - lo) / dx + 1e-6)) + 1


def estimate_particles(scene, scene_path=None) -> int:
    """Lattice points of every body (what build_particles will create), by arithmetic only (a
    mesh body: the lattice points of its bounding box, read from the mesh file)."""
    total = 0
    for b in scene.bodies:
        dx = b.dx or scene.resolution.dx
        n = 1
        if b.box is not None:
            box_lo, box_hi = b.box.lower, b.box.upper
        else:
            from .geometry_mesh import mesh_bounds

            bounds = mesh_bounds(b.mesh, scene.dimension, scene_path)
            if bounds is None:      # unreadable: build_particles says why
                continue
            box_lo, box_hi = bounds[0].tolist(), bounds[1].tolist()
        for lo, hi in zip(box_lo, box_hi):
            n *= _axis_count(lo, hi, dx)
            if n > 10 ** 18:
                break
        total += n
    return total


def _neighbours(scene) -> float:
    r = scene.resolution.support / scene.resolution.dx
    d = scene.dimension
    return {1: 2 * r, 2: math.pi * r * r, 3: 4.0 / 3.0 * math.pi * r ** 3}[d] + 1


def _where(scene_path, key):
    return f"{scene_path}: " if scene_path else ""


def _fmt_bytes(b: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if b < 1000 or unit == "PB":
            return f"{b:.3g} {unit}"
        b /= 1000
    return f"{b:.3g} PB"  # pragma: no cover


def check_size(scene, scene_path=None, out_dir=None) -> dict:
    """Particles, memory and output size from the config; refused above ``scene.limits``."""
    lim = scene.limits
    n = estimate_particles(scene, scene_path)
    w = _where(scene_path, None)
    if n > lim.max_particles:
        raise LimitError(f"{w}key 'resolution.dx' / 'bodies': the scene would have about {n:.3g} particles, "
                         f"above limits.max_particles = {lim.max_particles:.3g}; use a coarser dx or smaller "
                         f"bodies, or raise it with --set limits.max_particles={n:.3g}")
    mech = "mechanical" in scene.physics
    per = (_BYTES_PER_PARTICLE + _BYTES_PER_SLOT * _neighbours(scene)) * (3 if mech else 1)
    mem = n * per
    if scene.time.integrator == "implicit":
        mem *= 4                                  # sparse factorisation
    if mem > lim.max_memory_bytes:
        raise LimitError(f"{w}the scene needs about {_fmt_bytes(mem)} of memory ({n:.3g} particles), above "
                         f"limits.max_memory_bytes = {_fmt_bytes(lim.max_memory_bytes)}; raise it with "
                         f"--set limits.max_memory_bytes={mem:.3g} if the machine has it")
    frames = len({0.0, *scene.time.outputs, scene.time.end})
    values = (scene.dimension + 6) + (20 if mech else 0)
    out_bytes = frames * n * values * 8 * (2.4 if scene.output_vtu else 1.0)
    if out_bytes > lim.max_output_bytes:
        raise LimitError(f"{w}key 'time.outputs': {frames} output frames of {n:.3g} particles make about "
                         f"{_fmt_bytes(out_bytes)} of output, above limits.max_output_bytes = "
                         f"{_fmt_bytes(lim.max_output_bytes)}; write fewer frames (time.outputs, output_vtu: "
                         f"false) or raise it with --set limits.max_output_bytes={out_bytes:.3g}")
    check_room(w, out_dir, frames * n * values * 8, out_bytes)
    return {"particles": n, "memory_bytes": mem, "output_bytes": out_bytes}


def check_room(w: str, out_dir, largest_file: float, total: float) -> None:
    """Refuse up front (exit 4) when the file-size limit (ulimit -f) is below the estimated
    trajectory size or the free disk space below the estimated output; a failure the estimate
    misses is still caught when the write fails (exit 4, previous state kept)."""
    import os
    import resource

    from mdsph.errors import OutputWriteError

    soft, _ = resource.getrlimit(resource.RLIMIT_FSIZE)
    if soft != resource.RLIM_INFINITY and largest_file > soft:
        raise OutputWriteError(f"{w}the trajectory (particles.h5) will be about {_fmt_bytes(largest_file)}, above "
                               f"the file-size limit of {_fmt_bytes(soft)} (ulimit -f); nothing was written")
    if out_dir is not None:
        try:
            st = os.statvfs(out_dir)
        except OSError:
            return
        free = st.f_bavail * st.f_frsize
        if total > free:
            raise OutputWriteError(f"{w}the outputs will need about {_fmt_bytes(total)}, more than the "
                                   f"{_fmt_bytes(free)} free on the disk of {out_dir}; nothing was written")


def check_steps(scene, dt: float, n_particles: int, what: str, scene_path=None) -> int:
    """Refuse a run whose step count end/dt is above ``limits.max_steps`` (or whose
    particle-steps are above ``limits.max_particle_steps``) before the first step."""
    lim = scene.limits
    if not (dt > 0) or math.isinf(dt):
        return 0
    steps = scene.time.end / dt
    w = _where(scene_path, None)
    if steps > lim.max_steps:
        raise LimitError(f"{w}key 'time.dt': {what} dt = {dt:.3g} s over time.end = {scene.time.end:g} s is about "
                         f"{steps:.3g} steps, above limits.max_steps = {lim.max_steps:.3g}; use a larger dt or a "
                         f"shorter time.end, or raise it with --set limits.max_steps={steps:.3g}")
    work = steps * n_particles
    if work > lim.max_particle_steps:
        raise LimitError(f"{w}key 'time.end': about {steps:.3g} steps x {n_particles} particles = {work:.3g} "
                         f"particle-steps, above limits.max_particle_steps = {lim.max_particle_steps:.3g}; "
                         f"raise it with --set limits.max_particle_steps={work:.3g}")
    return int(math.ceil(steps))
