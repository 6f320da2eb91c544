"""``simulate`` for scenes with mechanical physics (TMC-SPH): particles, outputs, plots."""
from __future__ import annotations

import time as _time
from pathlib import Path

import numpy as np

from mdsph.errors import as_interrupt
from mdsph import signals
from mdsph.progress import info, progress_bar
from mdsph.safeio import ensure_subdir

from . import _threads
from ._threads import set_threads
from .cost import check_size, check_steps, estimate_particles
from .energy_ledger import balance, balance_summary
from .energy_ledger import observables as ledger_observables
from .coupled import CoupledSystem, energies, initial_state, mechanical_limit, run_coupled
from .particles import build_particles
from .scene import Scene
from .output import open_trajectory, read_first_frame, read_probe_history, read_series, stress_pairs
from .run_record import (SceneRun, make_plots, material_inputs, reference_errors,
                         seconds_since_process_start)
from .thermal import output_schedule

def coupled_fields(ps, st, system, velocity) -> dict[str, np.ndarray]:
    """The time-dependent fields of one output. ``stress`` is the mechanical (Cauchy) stress,
    columns in ``output.STRESS_COMPONENTS[dim]`` order (VTK's); ``constrained_thermal_stress``
    is -3 K alpha (T - T0), the stress a fully constrained body would carry (not the stress of
    this run: compare ``stress`` / ``von_mises_stress``)."""
    dim = ps.dim
    sig = system.sigma
    stress = np.stack([sig[:, a, b] for a, b in stress_pairs(dim)], axis=1)
    vm = von_mises_field(st.S)
    return {
        "temperature": st.T.copy(),
        "displacement": st.x[:, :dim] - ps.x,
        "velocity": velocity[:, :dim],
        "density": st.rho.copy(),
        "stress": stress,
        "von_mises_stress": np.where(ps.mech, vm, 0.0),
        "constrained_thermal_stress": system.sigma_th.copy(),
        "thermal_strain": ps.alpha * (st.T - ps.T_ref),
        "pressure": system.p.copy(),
        "plastic": st.plastic.copy(),
        "equivalent_plastic_strain": st.eps_p.copy(),
    }


def von_mises_field(S: np.ndarray) -> np.ndarray:
    """Equivalent stress sqrt(3/2 S:S) [Pa] of every particle's deviatoric stress S (n, 3, 3);
    the same formula as the kernels' per-particle ``von_mises``."""
    return np.sqrt(1.5 * np.einsum("iab,iab->i", S, S))


def run_coupled_scene(scene: Scene, out_dir: Path, *, scene_path: str | None = None, quiet: bool = False,
                      resume: bool = False) -> dict:
    t_wall0 = _time.perf_counter()
    out_dir = Path(out_dir)
    threads = set_threads(scene.numerics.threads)
    check_size(scene, scene_path, out_dir)
    if scene.time.dt != "auto":
        check_steps(scene, float(scene.time.dt), estimate_particles(scene), "the given", scene_path)
    ps = build_particles(scene, scene_path)
    times = output_schedule(scene.time.end, scene.time.outputs)
    # thermal limit from the static operator of the initial configuration
    from .operator_cache import thermal_operator_with_limit
    op, th_limit, th_method = thermal_operator_with_limit(ps, scene.heat_sources, scene.numerics.laplacian)
    g = np.zeros(3)
    if scene.body_force is not None:
        g[:ps.dim] = scene.body_force
    system = CoupledSystem(ps, scene.numerics, op.src, scene.numerics.laplacian, scene.time.dt_fraction,
                           th_limit, g, heat_op=op)
    st = initial_state(ps)
    if scene.time.dt == "auto":
        check_steps(scene, mechanical_limit(ps, st, scene.numerics.cfl, scene.numerics.inertia_scaling), ps.n,
                    "the mechanical (CFL)", scene_path)
    dt_user = None if scene.time.dt == "auto" else float(scene.time.dt)
    plane = "plane strain" if ps.dim == 2 else ("uniaxial strain" if ps.dim == 1 else "3D")
    from . import plot_worker
    plot_worker.start()     # matplotlib loads in a forked worker while the run goes (before any file is open)
    run = SceneRun(scene, ps, out_dir, {"scene": scene.name, "dx": ps.dx, "h": ps.h, "dimension": ps.dim,
                                        "laplacian": scene.numerics.laplacian,
                                        "physics": ",".join(scene.physics), "plane": plane},
                   resume=resume, quiet=quiet,
                   static={"initial_position": ps.x, "material_id": ps.material_id, "body_id": ps.body_id,
                           "fixed_temperature": ps.fixed.astype(np.int8), "mechanical": ps.mech.astype(np.int8),
                           "thermal_volume": op.volume, "thermal_mass": ps.rho * op.volume})

    e0 = system.thermal_energy(ps.T_init)

    def heat_ledger(state, t):
        return balance(system.thermal_energy(state.T), e0, system.ledger["boundary_J"], system.source_power() * t,
                       t, system.ledger["thermoelastic_J"])

    def on_output(k, t, state):
        v_sync = system.synchronized_velocity(state)
        system.stresses(state)
        fields = coupled_fields(ps, state, system, v_sync)
        en = energies(ps, state, system.mass, system.p, system.sigma_th, v_sync)
        run.write_output(k, state.step, t, state.x[:, :ps.dim], fields,
                         {"energy/kinetic": en["kinetic_J"], "energy/strain": en["strain_J"],
                          **ledger_observables(heat_ledger(state, t))})

    from .quasi_static import choose_mechanics
    mechanics, criterion = choose_mechanics(scene, ps)
    notices = mechanics_notices(scene, ps, mechanics)
    for text in notices:
        info(f"[yellow]note[/]: {text}", quiet)
    adaptive = scene.numerics.threads is None and _threads.env_threads() is None
    import numba
    governor = _threads.ThreadGovernor(numba.config.NUMBA_NUM_THREADS if adaptive else threads,
                                       enabled=adaptive, current=threads)

    def progress(t):
        bar.update(completed=t, step=st.step)
        governor.update()
        signals.check()

    t_int0 = _time.perf_counter()
    startup = seconds_since_process_start()
    ok = interrupted = False
    try:
        with signals.deferred(), \
                progress_bar(f"simulate {scene.name} (TMC-SPH)", total=float(scene.time.end), quiet=quiet, unit="s",
                             poll=lambda: {"completed": st.t, "step": st.step}) as bar:
            if mechanics == "quasi_static":
                from .quasi_static import run_quasi_static
                stats = run_quasi_static(system, st, times, on_output, on_progress=progress,
                                         frames_written=len(run.frame_times), on_tick=governor.update,
                                         resume=run.state,
                                         on_checkpoint=lambda meta, arrays, force: run.checkpoint(meta, arrays,
                                                                                                  force))
            else:
                stats = run_coupled(system, st, times, dt_user, scene.numerics.cfl, scene.time.force_dt, on_output,
                                    on_progress=progress, chunk=scene.numerics.chunk_steps, where=str(scene_path),
                                    resume=run.state,
                                    on_checkpoint=lambda meta, arrays, force: run.checkpoint(meta, arrays, force),
                                    frames_written=len(run.frame_times))
        ok = True
    except (KeyboardInterrupt, SystemError) as exc:
        ki = as_interrupt(exc)
        if ki is None:
            raise
        interrupted = True
        raise ki from None
    finally:
        if not ok:
            plot_worker.abandon()
        run.close(ok, interrupted)
    t_int = _time.perf_counter() - t_int0
    run.verify(times)
    h5path = out_dir / "particles.h5"
    energy_final = heat_ledger(st, float(times[-1]))
    hist = read_probe_history(h5path)
    errors = reference_errors(scene, ps, hist)
    energy_log = read_energies(h5path)
    files = [h5path] + ([run.vtu.pvd] if run.vtu is not None else [])
    files += make_plots(scene, ps, hist, out_dir)
    files += displacement_plots(scene, ps, hist, out_dir)
    if scene.analysis.field_snapshots:
        files += field_snapshots(scene, h5path, out_dir)
    plot_worker.finish()
    steps = stats["steps"]
    ratios = [e["kinetic_J"] / e["strain_J"] for e in energy_log if e["strain_J"] > 0]
    results = {
        "particles": ps.n,
        "mechanical_particles": int(np.count_nonzero(ps.mech)),
        "threads": threads,
        "thread_wait_policy": _threads.WAIT_POLICY,
        "thread_governor": governor.stats(),
        "physics": scene.physics,
        "mechanics": mechanics,
        "mechanics_criterion": criterion,
        "notices": notices,
        "plane": plane,
        "laplacian": scene.numerics.laplacian,
        "momentum_correction": (scene.numerics.momentum_correction if scene.numerics.gradient_correction
                                else "none (gradient_correction false: the paper's plain sums)"),
        "mass_scaling": ps.mass_scaling,
        "thermal_limit_s": th_limit,
        "thermal_limit_method": th_method,
        **stats,
        "integration_s": round(t_int, 4),
        "particle_steps_per_s": steps * ps.n / t_int if t_int > 0 else None,
        "output_times_s": times,
        "energies": energy_log,
        "max_kinetic_to_strain_energy": max(ratios) if ratios else None,
        "energy_balance": balance_summary(h5path, energy_final),
        "errors_vs_reference": errors,
        "final_temperature_range_K": [float(st.T.min()), float(st.T.max())],
        "max_displacement_m": float(np.max(np.linalg.norm(st.x[:, :ps.dim] - ps.x, axis=1))),
        "plastic_particles": int(np.count_nonzero(st.plastic)),
        "resumed_from_s": run.resumed["t"] if run.resumed else None,
        "process_start_to_first_step_s": startup,
        "wall_s": round(_time.perf_counter() - t_wall0, 4),
    }
    if not quiet:
        info(f"[green]simulate {scene.name}[/]: {ps.n} particles, {steps} mechanical steps "
             f"({stats['heat_substeps']} heat sub-steps), {t_int:.2f} s", quiet)
        for name, errs in errors.items():
            txt = ", ".join(f"{e['time']:g} s: {e['max_abs_temperature_error_K']:.3g} K" for e in errs)
            info(f"  max |T - analytical| along '{name}': {txt}", quiet)
    return {"results": results, "files": files, "inputs": material_inputs(ps), "after_summary": [run.finish]}


def read_energies(h5path: Path) -> list[dict]:
    """Kinetic and strain energy per output time, from particles.h5."""
    t, kin = read_series(h5path, "observables/energy/kinetic")
    _, stn = read_series(h5path, "observables/energy/strain")
    return [{"time": float(a), "kinetic_J": float(b), "strain_J": float(c)} for a, b, c in zip(t, kin, stn)]


def field_snapshots(scene, h5path: Path, out_dir: Path) -> list[Path]:
    """Displacement magnitude fields at each output time, particles drawn at their initial
    positions (as the paper's figures), each a square of its body's lattice spacing."""
    files = []
    with open_trajectory(h5path) as f:
        part = f["particles/all"]
        if "displacement" not in part or part["initial_position"].shape[-1] < 2:
            return files
        x0 = read_first_frame(part, "initial_position")
        dim = x0.shape[1]
        from .plots import lattice_spacing

        spacing = lattice_spacing(read_first_frame(part, "thermal_volume"), read_first_frame(part, "body_id"), dim) \
            if "thermal_volume" in part else None
        times = part["displacement/time"][...]
        for k, t in enumerate(times):
            if t <= 0:
                continue
            u = part["displacement/value"][k]
            path = out_dir / "plots" / f"displacement_field_{k:03d}.png"
            from . import plot_worker

            plot_worker.draw("field_snapshot", path, x0, np.linalg.norm(u, axis=1),
                             f"{scene.name}: displacement magnitude |u| at t = {t:g} s (initial positions)",
                             "displacement_magnitude", spacing=spacing)
            files.append(path)
    return files


def displacement_plots(scene, ps, probe_hist, out_dir: Path) -> list[Path]:
    """Displacement along each plotted probe vs the static thermal-strain solution."""
    files = []
    pdir = ensure_subdir(out_dir, "plots")
    for name in scene.analysis.plot_probes or list(ps.probes):
        hist = [(t, f) for t, f in probe_hist.get(name, []) if t > 0]
        if not hist or "displacement" not in hist[0][1]:
            continue
        idx, s = ps.probes[name]
        times = [t for t, _ in hist]
        ux = [f["displacement"][:, 0] for _, f in hist]
        ref = [static_thermal_displacement(ps, idx, f["thermal_strain"]) for _, f in hist]
        path = pdir / f"{name}_displacement_x.png"
        from . import plot_worker

        plot_worker.draw("probe_profiles", path, f"{scene.name}: u_x along '{name}' vs the static solution u = int alpha (T - T0) dx",
                             f"distance along {name} [m]", s, times, ux, ref, "displacement")
        files.append(path)
        # displacement field snapshots (particles at initial positions)
    return files


def static_thermal_displacement(ps, idx, thermal_strain_line):
    """u_x(x) of a free bar whose strain is the thermal strain, fixed at its centre:
    u(x) = int_{x_c}^{x} alpha dT dx' (the paper's 'epsilon = alpha dT' static solution)."""
    xs = ps.x[idx, 0]
    xc = 0.5 * (xs.min() + xs.max())
    order = np.argsort(xs)
    xs_s, e_s = xs[order], thermal_strain_line[order]
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (e_s[1:] + e_s[:-1]) * np.diff(xs_s))])
    uc = np.interp(xc, xs_s, cum)
    out = np.empty_like(cum)
    out[order] = cum - uc
    return out


def mechanics_notices(scene, ps, mechanics: str) -> list[str]:
    """Warnings about the chosen mechanics that do not stop the run (printed and kept in the
    summary's ``results.notices``)."""
    out = []
    scale = float(scene.numerics.inertia_scaling)
    plastic = ps.model is not None and bool(np.any(ps.model[ps.mech] == 2))
    if mechanics == "dynamic" and scale > 1.0 and plastic:
        out.append(f"time.mechanics dynamic with numerics.inertia_scaling {scale:g} on an elastic-plastic body: the "
                   f"scaled inertia over-responds to the thermal load and flows plastically where the solid does "
                   f"not (bare plate, dx 10 mm, 0-2 s, against the paper's inertia: von Mises 17 % of its peak "
                   f"away at 1e4, 5.6 % at 1e2; time.mechanics quasi_static 0.85 %: docs/speed-accuracy.md); for "
                   f"the plastic field use time.mechanics quasi_static or numerics.inertia_scaling 1")
    return out
