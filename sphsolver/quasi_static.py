"""Quasi-static TMC-SPH driver: the heat equation marches explicitly (as in the dynamic
driver), and at every thermal macro-step the solid is brought to static equilibrium of the
solver's own discrete momentum balance by kinetic-damping dynamic relaxation
(``kernels.quasi_static``), on the mechanical particles only.

Macro-steps: heat sub-steps (<= dt_fraction x the thermal limit, each output hit exactly)
are taken until the temperature of some mechanical particle moved by
``numerics.quasi_static.temperature_increment`` since the last equilibrium, or an output
time is reached; then the mechanics relaxes at the new temperatures. Prescribed velocity
components move their particles by v dt_macro at the start of the macro-step and are held
during the relaxation. The relaxation stops when the equilibrium residual
max_i |f_i| h / sigma_ref (f_i: out-of-balance force density at rest, sigma_ref: the largest
in-plane Cauchy stress magnitude, at least the largest thermal stress 3 K alpha |T - T0|
times 1e-3) is below ``residual_tolerance``; a macro-step that does not reach it within
``max_relaxation_steps`` is recorded (and raises when ``strict``). The J2 return of the
elastic-perfectly plastic particles is taken once per increment, on its trial stress, at
equilibrium (``return_mapping: increment``; ``path``: at every relaxation step), so the
relaxation's pseudo-time path does not flow plastically (``kernels.quasi_static``).

Why dynamic relaxation and not an assembled Newton solve: docs/speed-accuracy.md.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from mdsph.errors import InstabilityError

from .kernels.quasi_static import (commit_return, force_residual, relax_kinetic_damping, relaxation_check,
                                   returned_stress)
from .kernels.solid import cauchy_stress, scaled_accelerations
from .kernels.solid_args import FusedScratch, ReturnMapping, SchemeParams, SolidMaterial, SolidState, VelocityBC
from .kernels.solid_step import work_arrays
from .neighbours import build_neighbour_slots


# ------------------------------------------------------------------ choice of mechanics
def loading_to_transit_ratio(scene, ps) -> dict:
    """The ``time.mechanics: auto`` criterion. Loading time: the thermal diffusion time
    L_min^2 / D of the smallest mechanical body (L_min its smallest box extent, D = k/(rho c)),
    and L / |v| for a prescribed velocity; an initial velocity is an impact (ratio 0).
    Transit time: the largest mechanical body extent over the largest adiabatic wave speed
    of the scene's materials (without inertia scaling: a numerical lever, not physics)."""
    from .coupled import sound_speed

    mech_bodies = [k for k, b in enumerate(scene.bodies) if "mechanical" in (b.physics or scene.physics)]
    t_load = math.inf
    l_max = 0.0
    for k in mech_bodies:
        sel = ps.body_id == k
        if not sel.any():
            continue
        ext = ps.x[sel].max(axis=0) - ps.x[sel].min(axis=0) + ps.dx_p[sel].max()
        l_max = max(l_max, float(ext.max()))
        D = float(np.max(ps.k[sel] / (ps.rho[sel] * ps.c[sel])))
        t_load = min(t_load, float(ext.min()) ** 2 / D if D > 0 else math.inf)
    vmax = 0.0
    if ps.v_fixed is not None and ps.v_fixed_mask is not None and ps.v_fixed_mask.any():
        vmax = float(np.max(np.abs(np.where(ps.v_fixed_mask, ps.v_fixed, 0.0))))
    if vmax > 0:
        t_load = min(t_load, l_max / vmax)
    if ps.v_init is not None and np.any(ps.v_init[ps.mech] != 0):
        t_load = 0.0
    c = sound_speed(ps, ps.rho, 1.0)
    cmax = float(c.max()) if c.size else 0.0
    t_transit = l_max / cmax if cmax > 0 else math.inf
    ratio = t_load / t_transit if t_transit > 0 else math.inf
    return {"loading_time_s": t_load, "transit_time_s": t_transit, "ratio": ratio}


def choose_mechanics(scene, ps) -> tuple[str, dict]:
    """'quasi_static' or 'dynamic' for ``time.mechanics``; auto: quasi-static when the
    loading time exceeds ``numerics.quasi_static.auto_ratio`` (100) transit times and the
    artificial viscosity (the relaxation's zero-energy-mode control) is on."""
    mode = scene.time.mechanics
    crit = loading_to_transit_ratio(scene, ps)
    crit["threshold"] = scene.numerics.quasi_static.auto_ratio
    if mode == "auto":
        viscous = scene.numerics.beta1 > 0 or scene.numerics.beta2 > 0   # zero-energy-mode control
        mode = "quasi_static" if crit["ratio"] > crit["threshold"] and viscous else "dynamic"
        crit["chosen_by"] = "auto"
    else:
        crit["chosen_by"] = "config"
    return mode, crit


# ------------------------------------------------------------------ the mechanical sub-problem
class QuasiStaticSolver:
    """Owns the compressed mechanical arrays; ``system`` (coupled.CoupledSystem) provides the
    material arrays, the heat operator, the checks and the output stresses."""

    def __init__(self, system, st):
        ps, nm = system.ps, system.numerics
        self.system, self.ps, self.nm, self.qs = system, ps, nm, nm.quasi_static
        idx = np.flatnonzero(ps.mech)
        self.idx = idx
        n = idx.size
        self.n = n
        take = lambda a: np.ascontiguousarray(a[idx])  # noqa: E731
        self.mass, self.rho0, self.K = take(system.mass), take(system.rho0), take(system.K)
        self.alpha, self.T0, self.E = take(system.alpha), take(system.T0), take(system.E)
        self.nu, self.mu, self.c_v = take(ps.nu), take(ps.shear), take(ps.c)
        self.yield_stress, self.model = take(ps.yield_stress), take(ps.model)
        self.nl_a, self.nl_b = take(ps.nl_a), take(ps.nl_b)
        self.te_coef = take(system.te_coef)
        self.mech = np.ones(n, dtype=bool)
        self.fixed_mask = take(system.v_fixed_mask)
        self.v_target = take(system.v_fixed)          # prescribed velocities: displacement rate
        self.fixed_zero = np.zeros((n, 3))             # held during a relaxation
        self.any_fixed = bool(self.fixed_mask.any())
        self.P, self.Q = work_arrays(n, ps.dim)
        self.acc = np.zeros((n, 3))
        self.drho = np.zeros(n)
        self.L = np.zeros((n, 3, 3))
        self.te_sum = np.zeros(n)
        self.p = np.zeros(n)
        self.sigma = np.zeros((n, 3, 3))
        self.A = np.zeros((n, 3, 3))               # corrected stress over rho^2 (residual momentum sum)
        self.sigma_th = np.zeros(n)
        self.cs = np.zeros(n)
        self.res = np.zeros(n)
        # return_mapping increment: S is the increment's elastic trial stress during a relaxation
        # (its J2 return, S_ret, gives the forces) and the return is booked at equilibrium
        self.deferred = self.qs.return_mapping == "increment"
        self.substeps = self.qs.return_substeps
        self.S_ret = np.zeros((n, 3, 3))
        self.all_fixed = np.ones((n, 3), dtype=bool)
        self.last_dx, self.last_dt_macro = None, 0.0
        self.last_dT = self.cur_dT = 0.0
        self.zero_v = np.zeros((n, 3))
        self.skin = nm.skin * ps.h
        # argument groups of the relaxation kernel (plain tuples: kernels.solid_args)
        self.material = tuple(SolidMaterial(
            mech=self.mech, mass=self.mass, rho0=self.rho0, K=self.K, alpha=self.alpha, T0=self.T0, E=self.E,
            nu=self.nu, mu=self.mu, c_v=self.c_v, yield_stress=self.yield_stress, model=self.model,
            nl_a=self.nl_a, nl_b=self.nl_b, te_coef=self.te_coef))
        self.scheme = tuple(SchemeParams(
            h=ps.h, dim=ps.dim, correct=nm.gradient_correction, gnorm=system.gnorm,
            particle=system.particle_correction, beta1=nm.beta1,
            beta2=nm.beta2, gamma=nm.artificial_pressure, nbar=system.nbar, w_dp=system.w_dp,
            damping=0.0, s_m=nm.inertia_scaling, gravity=system.gravity))
        self.held = tuple(VelocityBC(fixed_mask=self.fixed_mask, fixed_v=self.fixed_zero, any_fixed=self.any_fixed))
        self.scratch = tuple(FusedScratch(P=self.P, Q=self.Q, acc=self.acc, drho=self.drho, L=self.L,
                                          te_sum=self.te_sum))
        self.gather(st)
        self.rebuild()
        # pseudo-time step of the relaxation: the CFL step of the (inertia-scaled) solid
        from .coupled import sound_speed
        c = sound_speed(ps, st.rho, nm.inertia_scaling)[idx]
        self.cs_max = float(c.max()) if n else 0.0
        self.dt = self.qs.cfl * ps.h / self.cs_max if n else 1.0
        self.l_max = float(np.max(np.ptp(self.x[:, :ps.dim], axis=0))) + ps.dx if n else 0.0
        self.relaxations = []
        self.total_steps = 0
        self.tick = None          # called between relaxation chunks (thread governor)

    def gather(self, st):
        i = self.idx
        self.x = np.ascontiguousarray(st.x[i])
        self.v = np.zeros((self.n, 3))
        self.rho = np.ascontiguousarray(st.rho[i])
        self.S = np.ascontiguousarray(st.S[i])
        self.strain = np.ascontiguousarray(st.strain[i])
        self.T = np.ascontiguousarray(st.T[i])
        self.plastic = np.ascontiguousarray(st.plastic[i])
        self.eps_p = np.ascontiguousarray(st.eps_p[i])
        self.S_base = self.S.copy()                  # start of the load increment (deferred return)
        self.B = np.zeros((self.n, 6))               # the frozen momentum correction (refreshed per relaxation call)
        frozen = bool(self.qs.frozen_correction)
        self.ret = tuple(ReturnMapping(deferred=self.deferred, S_base=self.S_base, substeps=self.substeps,
                                       frozen_B=frozen, B=self.B))
        self.step_return = tuple(ReturnMapping(deferred=False, S_base=self.S_base, substeps=1, frozen_B=False,
                                               B=self.B))

    def restore(self, q: dict, arrays: dict) -> None:
        """The relaxation's own state from a checkpoint (``_checkpoint``): the pseudo-step and
        the transit length of the first run (they were taken from its initial state), the
        neighbour list rebuilt from the same build positions, the predictor's last increment and
        the relaxation records."""
        self.dt, self.cs_max, self.l_max = q["dt"], q["cs_max"], q["l_max"]
        self.total_steps = q["total_steps"]
        self.last_dt_macro, self.last_dT = q["last_dt_macro"], q["last_dT"]
        self.last_dx = arrays["qs_last_dx"].copy() if q["has_last_dx"] else None
        self.relaxations = list(q["relaxations"])
        self.x_build = arrays["qs_x_build"].copy()
        self.nbr, self.cnt = build_neighbour_slots(self.x_build[:, :self.ps.dim], self.ps.h + self.skin)

    def state(self) -> tuple:
        """The state group of the step kernels (kernels.solid_args.SolidState): ``gather``
        rebinds the arrays, so it is taken afresh for each call."""
        return tuple(SolidState(x=self.x, v=self.v, rho=self.rho, S=self.S, strain=self.strain, T=self.T,
                                plastic=self.plastic, eps_p=self.eps_p))

    def scatter(self, st, T_before, dt_macro, x_before):
        i = self.idx
        st.x[i] = self.x
        st.rho[i] = self.rho
        st.S[i] = self.S
        st.strain[i] = self.strain
        st.T[i] += self.T - T_before                 # thermoelastic change of the relaxation
        st.plastic[i] = self.plastic
        st.eps_p[i] = self.eps_p
        st.v[i] = (self.x - x_before) / dt_macro if dt_macro > 0 else 0.0   # quasi-static velocity

    def rebuild(self):
        ps = self.ps
        self.nbr, self.cnt = build_neighbour_slots(self.x[:, :ps.dim], ps.h + self.skin)
        self.x_build = self.x.copy()

    # ------------------------------------------------------------ residual
    def residual_value(self) -> tuple[float, float, bool]:
        """Equilibrium residual at rest, max_i |f_i| h / sigma_ref, with the largest displacement
        since the neighbour build [m] and whether the state is finite (one kernel pass over the
        state besides the force evaluation: the relaxation checks it every ``check_steps``)."""
        ps, nm = self.ps, self.nm
        S = self.S
        if self.deferred:
            returned_stress(self.S, self.S_base, self.substeps, self.yield_stress, self.model, self.S_ret)
            S = self.S_ret
        cauchy_stress(S, self.rho, self.rho0, self.K, self.alpha, self.T, self.T0, self.mech, self.p,
                      self.sigma, self.sigma_th)
        scaled_accelerations(self.x, self.zero_v, self.rho, self.mass, self.sigma, self.p, self.E, self.K,
                             self.alpha, self.T0, self.c_v, self.mech, self.nbr, self.cnt, ps.h, ps.dim,
                             nm.beta1, nm.beta2, nm.artificial_pressure, self.system.nbar, self.system.w_dp,
                             self.system.gravity, 0.0, nm.inertia_scaling, self.cs, self.acc, self.system.gnorm,
                             self.system.particle_correction, self.fixed_mask, self.A)
        force_residual(self.acc, self.rho, nm.inertia_scaling, self.fixed_mask, self.res)
        if not self.n:
            return 0.0, 0.0, True
        s_max, th_max, r_max, moved, finite = relaxation_check(self.sigma, self.sigma_th, self.res, self.x,
                                                               self.x_build, self.S, ps.dim)
        self.s_ref = max(s_max, 1e-3 * th_max, 1e-30)
        return r_max * ps.h / self.s_ref, moved, finite

    def check_runaway(self, t: float, moved: float) -> None:
        """A relaxation whose particles moved further than the bodies' extent since the last
        neighbour build (it is rebuilt after skin/2) has diverged, even while its state is
        still finite: stop with a diagnostic before the neighbour search sees it."""
        if moved > self.l_max:
            i = int(np.argmax(np.linalg.norm(self.x - self.x_build, axis=1)))
            raise InstabilityError(
                f"quasi-static relaxation at t = {t:.6g} s diverged: particle {int(self.idx[i])} moved {moved:.3g} m "
                f"since the neighbour build (the bodies span {self.l_max:.3g} m); raise the artificial viscosity "
                f"(numerics.beta1, beta2), reduce numerics.quasi_static.cfl, or use time.mechanics: dynamic; "
                f"the last good output is kept")

    def balance(self) -> dict:
        """The force balance of the last ``residual_value`` evaluation (its accelerations at rest):
        sum of free forces, sum of reactions on prescribed components, |net| / gross."""
        d = self.ps.dim
        force = (self.mass * self.nm.inertia_scaling)[:, None] * self.acc      # N per unit depth^(3-d)
        free = np.where(self.fixed_mask, 0.0, force)[:, :d].sum(axis=0)
        reac = np.where(self.fixed_mask, force, 0.0)[:, :d].sum(axis=0)
        gross = float(np.sum(np.abs(force[:, :d]))) + 1e-300
        return {"sigma_ref_Pa": self.s_ref if self.n else 1e-30, "free_force_sum": free.tolist(),
                   "reaction_sum": reac.tolist(), "net_force_over_gross": float(np.linalg.norm(free + reac) / gross)}

    # ------------------------------------------------------------ one equilibrium
    def shock(self) -> int:
        """The step load at t = 0 (held faces, initial temperatures away from T0) is a dynamic
        event whatever the later loading: ``shock_transits`` wave transit times of plain
        explicit dynamics (artificial viscosity only) before the first relaxation, so its
        overshoot and the plastic flow it causes are those of the dynamic solver."""
        nsteps = self._transit_steps(self.qs.shock_transits)
        if nsteps <= 0:
            return 0
        relax_kinetic_damping(self.state(), self.material, (self.nbr, self.cnt), self.scheme, self.held, self.dt,
                              self.scratch, self.step_return, nsteps, 0.0, False)
        self.S_base[:] = self.S                 # the deferred return starts from the shock's state
        moved = float(np.max(np.linalg.norm(self.x - self.x_build, axis=1))) if self.n else 0.0
        if moved > 0.5 * self.skin:
            self.check_runaway(0.0, moved)
            self.rebuild()
        return nsteps

    def relax(self, t: float, shock: bool = False) -> dict:
        qs = self.qs
        chunk = qs.check_steps
        steps = self.shock() if shock else 0
        resets = 0
        ke = 0.0
        r, _, _ = self.residual_value()
        while r > qs.residual_tolerance and steps < qs.max_relaxation_steps:
            ke, rs = relax_kinetic_damping(self.state(), self.material, (self.nbr, self.cnt), self.scheme,
                                           self.held, self.dt, self.scratch, self.ret, chunk, ke)
            steps += chunk
            resets += rs
            r, moved, finite = self.residual_value()
            if not finite:
                raise InstabilityError(f"quasi-static relaxation at t = {t:.6g} s diverged (non-finite state); "
                                       f"use time.mechanics: dynamic or reduce numerics.cfl")
            self.check_runaway(t, moved)
            if moved > 0.5 * self.skin:
                self.rebuild()
                r, _, _ = self.residual_value()
            if self.tick is not None:
                self.tick()
        bal = self.balance()          # of the state the last check evaluated (it is the final one)
        self.v[:] = 0.0
        self.total_steps += steps
        rec = {"time": t, "steps": steps, "resets": resets, "residual": r, **bal,
               "converged": bool(r <= qs.residual_tolerance)}
        self.relaxations.append(rec)
        if not rec["converged"] and qs.strict:
            raise InstabilityError(f"quasi-static equilibrium not reached at t = {t:.6g} s: residual {r:.3g} > "
                                   f"{qs.residual_tolerance:g} after {steps} relaxation steps; raise "
                                   f"numerics.quasi_static.max_relaxation_steps or use time.mechanics: dynamic")
        return rec

    def predict(self, dt_macro: float) -> int:
        """Predictor: drive every particle along the extrapolated displacement increment (the
        last macro-step's, scaled by the ratio of the largest temperature increments, or of
        the durations without one; prescribed components by v dt_macro)
        over ``predictor_steps`` pseudo-steps of constant velocity, through the same rate
        equations (the strain, stress and plastic updates stay consistent). Returns steps."""
        qs = self.qs
        npred = qs.predictor_steps or (20 if self.any_fixed else 0)   # prescribed motion needs a drive
        if npred <= 0 or dt_macro <= 0:
            return 0
        dx = np.zeros((self.n, 3))
        if self.last_dx is not None and self.last_dt_macro > 0:
            # the thermal part of the increment scales with the temperature increment (the
            # macro-steps are triggered by it; their durations grow as the diffusion slows), a
            # purely mechanical one with time
            if self.last_dT > 0 and self.cur_dT > 0:
                ratio = self.cur_dT / self.last_dT
            else:
                ratio = dt_macro / self.last_dt_macro
            dx[:] = self.last_dx * (qs.predictor_factor * ratio)
        if self.any_fixed:
            dx[self.fixed_mask] = dt_macro * self.v_target[self.fixed_mask]
        if not dx.any():
            return 0
        v_drive = dx / (npred * self.dt)
        self.v[:] = v_drive
        driven = tuple(VelocityBC(fixed_mask=self.all_fixed, fixed_v=v_drive, any_fixed=True))
        relax_kinetic_damping(self.state(), self.material, (self.nbr, self.cnt), self.scheme, driven, self.dt,
                              self.scratch, self.ret, npred, 0.0)
        self.v[:] = 0.0
        return npred

    def _transit_steps(self, transits: float) -> int:
        """Pseudo-steps of ``transits`` wave transit times l_max / c_max (0 without a wave speed)."""
        c = self.cs_max
        return int(math.ceil(transits * self.l_max / (c * self.dt))) if c > 0 else 0

    def ramp(self, T_target: np.ndarray) -> tuple[int, np.ndarray]:
        """Ramp the temperatures from their present values to ``T_target`` linearly over
        ``ramp_transits`` wave transit times of kinetic-damping relaxation (in up to 10 equal
        pieces), instead of a jump: the solid then follows the load instead of overshooting it
        into plastic flow. Returns the steps taken and the ramp's thermoelastic change of T."""
        nsteps = self._transit_steps(self.qs.ramp_transits)
        pieces = min(nsteps, 10)
        T_start = self.T.copy()
        te = np.zeros(self.n)
        ke = 0.0
        done = 0
        for j in range(1, pieces + 1):
            base = T_start + (j / pieces) * (T_target - T_start) + te
            self.T[:] = base
            n_j = nsteps * j // pieces - done
            ke, _ = relax_kinetic_damping(self.state(), self.material, (self.nbr, self.cnt), self.scheme, self.held,
                                          self.dt, self.scratch, self.ret, n_j, ke)
            done += n_j
            te += self.T - base
        return done, te

    def macro_step(self, st, dt_macro: float, T_eq: np.ndarray | None = None) -> list[dict]:
        """Bring the solid from the last equilibrium (temperatures ``T_eq`` of the mechanical
        particles, None: a step load at the current temperatures) to equilibrium at the
        current temperatures ``st.T``, in m = ceil(max |dT| / temperature_increment) equal
        temperature sub-increments (the heat equation's own step can be far larger than the
        load increment the plastic path needs): drive the predicted / prescribed displacement
        increment, relax. The thermoelastic change the relaxations book is added to st.T."""
        i = self.idx
        x_before = np.ascontiguousarray(st.x[i])
        T_now = np.ascontiguousarray(st.T[i])
        shock = T_eq is None and self.qs.shock_transits > 0
        if T_eq is None or self.n == 0:
            m, T_eq = 1, T_now
        else:
            dT = float(np.max(np.abs(T_now - T_eq)))
            m = max(1, int(math.ceil(dT / self.qs.temperature_increment - 1e-9)))
        recs = []
        booked = np.zeros(self.n)                     # thermoelastic change of the relaxations
        for k in range(1, m + 1):
            T_k = T_eq + (k / m) * (T_now - T_eq) + booked
            te_ramp = 0.0
            if self.qs.ramp_transits > 0 and not shock:
                n_ramp, te_ramp = self.ramp(T_k)
                self.total_steps += n_ramp
            self.T[:] = T_k + te_ramp
            x_k = self.x.copy()
            self.cur_dT = float(np.max(np.abs(T_now - T_eq))) / m
            npred = self.predict(dt_macro / m)
            self.total_steps += npred
            rec = self.relax(st.t, shock=shock)
            if self.deferred:     # the increment's return mapping, at its equilibrium
                rec["yielded"] = int(commit_return(self.S, self.S_base, self.substeps, self.eps_p, self.plastic,
                                                   self.mu, self.yield_stress, self.model))
            rec["predictor_steps"] = npred
            rec["increment"] = [k, m]
            booked += self.T - T_k
            if dt_macro > 0:
                self.last_dx = self.x - x_k
                self.last_dt_macro = dt_macro / m
                self.last_dT = self.cur_dT
            recs.append(rec)
        self.T[:] = T_now + booked
        self.scatter(st, T_now, dt_macro, x_before)
        # the relaxations' thermoelastic change enters st.T: book its energy
        self.system.ledger["thermoelastic_J"] += float(np.dot(self.system.heat_capacity_h[i], booked))
        return recs


def _checkpoint(system, st, solver, k: int, done: int, plan, heat_steps: int, macro: int, initial: bool,
                T_eq, t_eq: float) -> tuple[dict, dict]:
    """The quasi-static driver's whole state between macro-steps (meta, arrays): the coupled
    state, the system's counters and ledger, the relaxation's own state (pseudo-step, neighbour
    build positions, predictor increment, relaxation records) and the loop position (output
    interval k, heat steps done of its plan (nsteps, dt_h, t0))."""
    from .coupled import state_meta

    meta = {**state_meta(system, st), "driver": "quasi_static", "interval": k,
            "done": done, "plan": list(plan) if plan is not None else None, "heat_steps": heat_steps,
            "macro": macro, "initial": initial, "t_eq": t_eq, "has_T_eq": T_eq is not None,
            "qs": {"dt": solver.dt, "cs_max": solver.cs_max, "l_max": solver.l_max,
                   "total_steps": solver.total_steps, "last_dt_macro": solver.last_dt_macro,
                   "last_dT": solver.last_dT, "has_last_dx": solver.last_dx is not None,
                   "relaxations": solver.relaxations}}
    arrays = {f"state_{name}": v for name, v in st.arrays().items()}
    arrays["qs_x_build"] = solver.x_build
    arrays["qs_last_dx"] = solver.last_dx if solver.last_dx is not None else np.zeros((solver.n, 3))
    arrays["qs_T_eq"] = T_eq if T_eq is not None else np.zeros(solver.n)
    return meta, arrays


def run_quasi_static(system, st, times: list[float], on_output: Callable, on_progress: Callable | None = None,
                     on_checkpoint: Callable | None = None, frames_written: int = 0,
                     on_tick: Callable | None = None, resume: tuple[dict, dict] | None = None) -> dict:
    """March the heat equation through ``times`` (outputs hit exactly) with a mechanical
    equilibrium at every macro-step. Returns statistics (the summary's ``quasi_static``).
    ``on_checkpoint(meta, arrays, force)`` after every macro-step inside an output interval
    (force False: the run record's clock decides) and after every output (force True);
    ``resume`` (a checkpoint's meta and arrays) continues from one bit for bit."""
    from .coupled import initial_state, restore_state

    qs = system.numerics.quasi_static
    k0, done0, plan0 = 0, 0, None
    heat_steps = 0
    macro = 0
    initial = False
    T_eq, t_eq = None, st.t
    if resume is None:
        system.rebuild_heat(st)               # heat operator (the mechanics has its own list)
    else:
        meta, arrays = resume
        if meta.get("driver") != "quasi_static":
            raise ValueError("the checkpoint was written by the dynamic driver, this run is quasi-static: "
                             "remove checkpoint.h5 (or use --force) to start over")
        system.rebuild_heat(initial_state(system.ps))     # the operator the run built at t = 0
        restore_state(system, st, meta, arrays)
        k0, done0, plan0 = meta["interval"], meta["done"], meta["plan"]
        heat_steps, macro, initial, t_eq = meta["heat_steps"], meta["macro"], meta["initial"], meta["t_eq"]
    system.last_dt = None                     # outputs take st.v as it is (quasi-static velocity)
    solver = QuasiStaticSolver(system, st)
    if resume is not None:
        solver.restore(meta["qs"], arrays)
        if meta["has_T_eq"]:
            T_eq = arrays["qs_T_eq"].copy()
    solver.tick = on_tick
    heat_dt_max = system.dt_fraction * system.thermal_limit
    mech_idx = solver.idx
    for k in range(k0, len(times)):
        t_out = times[k]
        if t_out > st.t and not initial:
            # equilibrium of the initial state (held faces: a step load), after the t = 0 output
            # (which shows the initial configuration, as the dynamic driver's does)
            solver.macro_step(st, 0.0)
            initial = True
            T_eq, t_eq = st.T[mech_idx].copy(), st.t
        if t_out > st.t:
            if k == k0 and plan0 is not None:           # resumed inside this interval: its own plan
                nsteps, dt_h, t0 = int(plan0[0]), float(plan0[1]), float(plan0[2])
                done = done0
            else:
                span = t_out - st.t
                nsteps = max(1, int(math.ceil(span / heat_dt_max * (1 - 1e-12))))
                dt_h = span / nsteps
                t0, done = st.t, 0
            while done < nsteps:
                m = min(qs.heat_chunk, nsteps - done)
                system.heat_steps(st.T, dt_h, m)
                done += m
                heat_steps += m
                st.t = t0 + done * dt_h
                dT = float(np.max(np.abs(st.T[mech_idx] - T_eq))) if mech_idx.size else 0.0
                if dT >= qs.temperature_increment or done == nsteps:
                    if done == nsteps:
                        st.t = t_out
                    macro += len(solver.macro_step(st, st.t - t_eq, T_eq))
                    T_eq = st.T[mech_idx].copy()
                    t_eq = st.t
                    system.check(st)
                    if on_progress is not None:
                        on_progress(st.t)
                    if on_checkpoint is not None and done < nsteps:
                        st.step = heat_steps
                        on_checkpoint(*_checkpoint(system, st, solver, k, done, (nsteps, dt_h, t0), heat_steps,
                                                   macro, initial, T_eq, t_eq), False)
        st.step = heat_steps
        if k < frames_written:
            continue
        on_output(k, t_out, st)
        if on_checkpoint is not None:
            on_checkpoint(*_checkpoint(system, st, solver, k + 1, 0, None, heat_steps, macro, initial, T_eq, t_eq),
                          True)
    rel = solver.relaxations
    worst = max(rel, key=lambda r: r["residual"]) if rel else None
    system.heat_substeps = heat_steps
    return {
        "steps": solver.total_steps, "dt_min_s": solver.dt, "dt_max_s": solver.dt,
        "mechanical_limit_s": solver.dt, "heat_dt_max_s": heat_dt_max, "heat_substeps": heat_steps,
        "neighbour_rebuilds": system.rebuilds, "heat_operator_rebuilds": system.heat_rebuilds,
        "quasi_static": {
            "method": "kinetic-damping dynamic relaxation of the explicit SPH momentum balance per macro-step",
            "macro_steps": macro + 1,
            "heat_steps_with_equilibrium": len({r["time"] for r in rel}),
            "relaxation_steps": solver.total_steps,
            "temperature_increment_K": qs.temperature_increment,
            "residual_tolerance": qs.residual_tolerance,
            "max_residual": worst["residual"] if worst else None,
            "max_residual_time_s": worst["time"] if worst else None,
            "all_converged": all(r["converged"] for r in rel),
            "final": rel[-1] if rel else None,
            "unconverged_macro_steps": sum(1 for r in rel if not r["converged"]),
        },
    }
