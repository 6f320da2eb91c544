"""Thermo-mechanically coupled SPH (TMC-SPH) driver: explicit mechanics (central-difference
leapfrog: velocities at half steps) with the heat equation sub-cycled or multi-rate.

``CoupledSystem`` holds the discretised system (per-particle constants, neighbour lists, heat
operator, work arrays) and advances a ``CoupledState`` by one step; ``run_coupled`` is the
driver loop (``quasi_static.run_quasi_static`` the other one, on the same system).

Per mechanical step n -> n+1 (dt), one call of kernels.solid_step.leapfrog_step (fused,
tested to round-off against the per-term reference kernels of kernels.solid named here):
  1. sigma^n from rho^n, S^n, T^n (EOS + thermal term)          kernels.solid.cauchy_stress
  2. a^n (momentum, viscosity, artificial pressure, body force)  kernels.solid.momentum_rate
  3. v^{n+1/2} = v^{n-1/2} + dt a^n, prescribed components imposed
  4. l, drho/dt, sum V v.gradW from (x^n, v^{n+1/2})            kernels.solid.density_rate_and_velocity_gradient
  5. rho^{n+1}, S^{n+1} (Jaumann + model), T += dt * thermoelastic rate
  6. x^{n+1} = x^n + dt v^{n+1/2}
Outputs recompute sigma, p and the accelerations with the reference kernels.
  7. heat conduction: the time accumulated since the last heat update is integrated with
     forward-Euler sub-steps no longer than dt_fraction x the thermal limit, on the pair
     coefficients of the reference configuration (numerics.heat_configuration, default: the
     scene's static operator) or of the current one (rebuilt when particles moved more than
     thermal_rebuild_tolerance x dx). When the thermal limit is the smaller one this
     sub-cycles the heat inside each mechanical step; when it is the larger, the heat is
     advanced once every few mechanical steps (multi-rate).
Neighbour lists use a skin and are rebuilt when a particle moved more than skin/2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from mdsph.errors import InstabilityError, StabilityLimitError

from .heat_operator import build_heat_pairs
from .kernels.heat import boundary_heat_power, conduction_rate, explicit_heat_steps_ledger
from .kernels.lucy import lucy_w
from .kernels.solid import (adiabatic_sound_speed, cauchy_stress, lattice_gradient_normalisation,
                            scaled_accelerations)
from .kernels.solid_args import FusedScratch, SchemeParams, SolidMaterial, SolidState, step_return_mapping
from .kernels.solid_step import leapfrog_step, work_arrays
from .neighbours import build_neighbour_slots, slot_pairs
from .particles import ParticleSet


@dataclass
class CoupledState:
    t: float
    step: int
    x: np.ndarray        # (N, 3) positions [m] (unused components zero)
    v: np.ndarray        # (N, 3) velocities at the last half step [m/s]
    rho: np.ndarray      # (N,) [kg/m^3]
    S: np.ndarray        # (N, 3, 3) deviatoric stress [Pa]
    strain: np.ndarray   # (N, 3, 3) accumulated small strain
    T: np.ndarray        # (N,) [K]
    plastic: np.ndarray  # (N,) int8
    eps_p: np.ndarray    # (N,) equivalent plastic strain
    heat_clock: float = 0.0

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in SolidState._fields}

    def solid_state(self) -> tuple:
        """The state group of the step kernels (kernels.solid_args.SolidState, as a plain tuple)."""
        return (self.x, self.v, self.rho, self.S, self.strain, self.T, self.plastic, self.eps_p)


def pad3(a: np.ndarray) -> np.ndarray:
    """(N, dim) -> (N, 3) with zero unused components (the pair kernels' layout)."""
    out = np.zeros((a.shape[0], 3), dtype=a.dtype)
    out[:, :a.shape[1]] = a
    return out


def initial_state(ps: ParticleSet) -> CoupledState:
    """State at t = 0; positions and velocities are stored padded to (N, 3)."""
    n = ps.n
    return CoupledState(0.0, 0, pad3(ps.x), pad3(ps.v_init), ps.rho.copy(), np.zeros((n, 3, 3)),
                        np.zeros((n, 3, 3)), ps.T_init.copy(), np.zeros(n, np.int8), np.zeros(n))


def sound_speed(ps: ParticleSet, rho: np.ndarray, inertia_scaling: float = 1.0) -> np.ndarray:
    """Wave speed [m/s] for the CFL limit, the viscosity and the speed watch (0 for
    thermal-only particles): the paper's c = sqrt(E/rho), stiffened by the thermoelastic
    coupling to the adiabatic value c^2 = [E + (3 K alpha)^2 T0/(rho c_v)]/rho (the coupled
    equations propagate waves at that speed; ignoring it underestimates the speed by 30% in
    the paper's E = 1 Pa scene and by orders of magnitude for stiff, light, expansive
    materials), divided by sqrt(inertia_scaling). Same kernel as the time step uses."""
    out = np.zeros(ps.n)
    E = np.where(ps.mech, ps.youngs, 0.0)
    K = np.where(ps.mech, ps.bulk_modulus, 0.0)
    adiabatic_sound_speed(E, K, ps.alpha, ps.T_ref, ps.c, rho, float(inertia_scaling), ps.mech, out)
    return out


def mechanical_limit(ps: ParticleSet, state: CoupledState, cfl: float, inertia_scaling: float = 1.0) -> float:
    """Paper Eq. (Mechanical_time_integration): dt <= c_s h / max_i (c_i + |v_i|)."""
    c = sound_speed(ps, state.rho, inertia_scaling)
    speed = np.linalg.norm(state.v, axis=1)
    denom = np.max(np.where(ps.mech, c + speed, 0.0))
    return np.inf if denom <= 0 else cfl * ps.h / denom


def energies(ps: ParticleSet, st: CoupledState, mass: np.ndarray, p: np.ndarray,
             sigma_th: np.ndarray, velocity: np.ndarray | None = None) -> dict:
    """Kinetic and elastic strain energy [J per unit depth^(3-d)] of mechanical particles."""
    m = mass
    mech = ps.mech
    v = st.v if velocity is None else velocity
    kin = 0.5 * float(np.sum((m * np.sum(v ** 2, axis=1))[mech]))
    vol = (m / st.rho)[mech]
    mu = ps.shear[mech]
    K = ps.bulk_modulus[mech]
    SS = np.einsum("iab,iab->i", st.S[mech], st.S[mech])
    mean = -(p[mech] - sigma_th[mech])  # mean stress of the elastic part: -(p + 3K alpha dT)
    strain_e = float(np.sum(vol * (SS / (4.0 * np.where(mu > 0, mu, np.inf)) + mean ** 2 / (2.0 * K))))
    return {"kinetic_J": kin, "strain_J": strain_e}


@dataclass
class CoupledSystem:
    """The coupled TMC-SPH system of a particle set: per-particle constants, the mechanics and
    heat neighbour lists, the heat operator and the work arrays. ``step`` advances a
    CoupledState by one mechanical step (and the heat by its sub-steps); the drivers
    (``run_coupled``, ``quasi_static.run_quasi_static``) march it. The material, scheme and
    scratch argument groups of the fused step are built once here (kernels.solid_args): the
    arrays they hold may change in place, the attributes must not be rebound."""
    ps: ParticleSet
    numerics: object
    sources_rate: np.ndarray
    laplacian: str
    dt_fraction: float
    thermal_limit: float
    gravity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    heat_op: object = None   # the scene's static thermal operator (reference configuration)

    def __post_init__(self):
        ps = self.ps
        self.mass = ps.rho * ps.vol               # constant particle masses
        self.rho0 = ps.rho.copy()
        self.K = np.where(ps.mech, ps.bulk_modulus, 0.0)
        self.alpha = ps.alpha
        self.T0 = ps.T_ref
        self.te_coef = np.where(ps.mech & ~ps.fixed,
                                3.0 * self.K * self.alpha * self.T0 / (ps.rho * ps.c), 0.0)
        self.skin = self.numerics.skin * ps.h
        # lattice normalisation of the momentum sum's kernel gradient (removes the P-wave bias)
        # (with the corrected velocity gradient only: the plain sums of the paper stay dual to each other)
        nm_ = self.numerics
        corrected = nm_.gradient_correction and nm_.momentum_correction != "none"
        self.gnorm = lattice_gradient_normalisation(ps.dx, ps.h, ps.dim) if corrected else 1.0
        # 'particle': the stress of the momentum sum carries each particle's M_i^-1 (gnorm then
        # normalises the viscosity and artificial pressure only)
        self.particle_correction = bool(corrected and nm_.momentum_correction == "particle")
        self.w_dp = lucy_w(ps.dx, ps.h, ps.dim)
        self.nbar = lucy_w(0.0, ps.h, ps.dim) / self.w_dp if self.w_dp > 0 else 0.0
        n = ps.n
        self.L = np.zeros((n, 3, 3))
        self.drho = np.zeros(n)
        self.te_sum = np.zeros(n)
        self.acc = np.zeros((n, 3))
        self.x0 = pad3(ps.x)
        self.v_fixed_mask = np.zeros((n, 3), dtype=bool)
        self.v_fixed_mask[:, :ps.dim] = ps.v_fixed_mask
        self.v_fixed = pad3(ps.v_fixed)
        self.any_fixed_v = bool(self.v_fixed_mask.any())
        self.v_schedule = getattr(ps, "v_schedule", None)   # time-dependent prescribed velocities
        self.sigma = np.zeros((n, 3, 3))
        self.A = np.zeros((n, 3, 3))               # corrected stress over rho^2 (reference momentum sum)
        self.p = np.zeros(n)
        self.sigma_th = np.zeros(n)
        self.work = np.zeros(n)
        self.P, self.Q = work_arrays(n, ps.dim)    # packed neighbour rows of the fused step
        self.cs = np.zeros(n)
        self.E = np.where(ps.mech, ps.youngs, 0.0)
        # argument groups of the fused step (plain tuples: kernels.solid_args)
        self.material = tuple(SolidMaterial(
            mech=ps.mech, mass=self.mass, rho0=self.rho0, K=self.K, alpha=self.alpha, T0=self.T0, E=self.E,
            nu=ps.nu, mu=ps.shear, c_v=ps.c, yield_stress=ps.yield_stress, model=ps.model, nl_a=ps.nl_a,
            nl_b=ps.nl_b, te_coef=self.te_coef))
        self.scheme = tuple(SchemeParams(
            h=ps.h, dim=ps.dim, correct=nm_.gradient_correction, gnorm=self.gnorm,
            particle=self.particle_correction, beta1=nm_.beta1,
            beta2=nm_.beta2, gamma=nm_.artificial_pressure, nbar=self.nbar, w_dp=self.w_dp, damping=nm_.damping,
            s_m=nm_.inertia_scaling, gravity=self.gravity))
        self.scratch = tuple(FusedScratch(P=self.P, Q=self.Q, acc=self.acc, drho=self.drho, L=self.L,
                                          te_sum=self.te_sum))
        self.step_return = step_return_mapping()     # the J2 return at every step
        self.rebuilds = 0
        self.last_dt = None
        self.heat_rebuilds = 0
        self.heat_substeps = 0
        # heat_coupling continuous: the rate dT/dt [K/s] frozen over the current heat step and
        # the boundary power [W] at its start (the ledger books dt x that power per step)
        self.heat_rate = np.zeros(n)
        self.heat_power_in = 0.0
        self.continuous_heat = nm_.heat_coupling == "continuous"
        # energy ledger of the heat equation [J; J/m in 2D, J/m^2 in 1D]: what entered through
        # held particles and what the thermoelastic term converted (exact for the discrete updates)
        self.ledger = {"boundary_J": 0.0, "thermoelastic_J": 0.0}
        if self.heat_op is not None:   # capacities of the scene's operator (rebuild_heat may refine them)
            self._set_heat_capacity(self.heat_op.heat_capacity, self.heat_op.held_rows)

    # ---------------------------------------------------------------- neighbours
    def rebuild(self, st: CoupledState):
        """Mechanics neighbour list (radius h + skin, mechanical particles only: thermal-only
        neighbours contribute nothing to the solid's sums, and a finely resolved thermal-only
        body must not widen the mechanical pair loops), then the heat operator."""
        ps = self.ps
        x = st.x[:, :ps.dim]
        if ps.mech.all():
            self.nbr, self.cnt = build_neighbour_slots(x, ps.h + self.skin)
        else:
            idx = np.flatnonzero(ps.mech).astype(np.int32)
            sub, cnt_sub = build_neighbour_slots(x[idx], ps.h + self.skin) if idx.size else (
                np.zeros((0, 1), np.int32), np.zeros(0, np.int32))
            width = max(int(sub.shape[1]), 1)
            self.nbr = np.repeat(np.arange(ps.n, dtype=np.int32)[:, None], width, axis=1)
            self.cnt = np.zeros(ps.n, np.int32)
            if idx.size:
                self.nbr[idx, :sub.shape[1]] = idx[sub]
                self.cnt[idx] = cnt_sub
        self.x_build = st.x.copy()
        self.rebuilds += 1
        self._check_pairs(st)
        if self.numerics.heat_configuration != "reference" or getattr(self, "a_heat", None) is None:
            self.rebuild_heat(st)

    def rebuild_heat(self, st: CoupledState):
        """Conduction pair coefficients on the reference (initial, built once: the scene's static
        thermal operator) or the current configuration, on their own neighbour list: all
        particles, pairs within h_ij = (h_i + h_j)/2 (per-body resolutions). One builder for
        both: :func:`sphsolver.heat_operator.build_heat_pairs`."""
        ps = self.ps
        if self.numerics.heat_configuration == "reference" and self.heat_op is not None:
            self.nbr_h, self.cnt_h, self.a_heat = self.heat_op.nbr, self.heat_op.cnt, self.heat_op.a
            self._set_heat_capacity(self.heat_op.heat_capacity, self.heat_op.held_rows)
        else:
            if self.numerics.heat_configuration == "reference":
                x, rho = self.x0, self.rho0
            else:
                x, rho = st.x, st.rho
            scale = self.rho0 / rho                    # cells follow the density (mass kept)
            hp = build_heat_pairs(x, dim=ps.dim, h_p=ps.h_p, fixed=ps.fixed, conductivity=ps.k, rho=rho, c=ps.c,
                                  scheme=self.laplacian, lattice_vol=ps.vol * scale,
                                  cell_vol=ps.cell_vol * scale, ext=ps.cell_ext)
            self.nbr_h, self.cnt_h, self.a_heat = hp.nbr, hp.cnt, hp.a
            self._set_heat_capacity(hp.heat_capacity, hp.held_rows)
        self.x_heat = st.x.copy()
        self.heat_rebuilds += 1

    def _set_heat_capacity(self, heat_capacity: np.ndarray, held_rows: np.ndarray) -> None:
        """The heat operator's capacities m_i c_i [J/K] and held pairs (the ledger's), and
        m_i c_i te_coef_i, which turns a step's te_sum into its thermoelastic energy (one dot
        product per step, no temporary)."""
        self.heat_capacity_h, self.held_rows_h = heat_capacity, held_rows
        self.te_energy_weight = heat_capacity * self.te_coef

    def _check_pairs(self, st: CoupledState):
        ps = self.ps
        dmin = self.numerics.min_pair_distance * ps.dx
        rows, cols, _ = slot_pairs(self.nbr, self.cnt)
        both = ps.mech[rows] & ps.mech[cols]
        if not both.any():
            return
        d = np.linalg.norm(st.x[rows[both]] - st.x[cols[both]], axis=1)
        k = int(np.argmin(d))
        if d[k] < dmin:
            i, j = rows[both][k], cols[both][k]
            raise InstabilityError(
                f"unstable at step {st.step} (t = {st.t:.6g} s): particles {i} and {j} interpenetrate "
                f"(distance {d[k]:.3g} m < {self.numerics.min_pair_distance:g} dx) at "
                f"{np.round(st.x[i], 6).tolist()}; increase the artificial viscosity or reduce dt; "
                f"the last good output is kept")

    # ---------------------------------------------------------------- stepping
    def stresses(self, st: CoupledState):
        cauchy_stress(st.S, st.rho, self.rho0, self.K, self.alpha, st.T, self.T0, self.ps.mech,
                      self.p, self.sigma, self.sigma_th)

    def accelerations(self, st: CoupledState):
        ps, nm = self.ps, self.numerics
        self.stresses(st)
        scaled_accelerations(st.x, st.v, st.rho, self.mass, self.sigma, self.p, self.E, self.K, self.alpha,
                             self.T0, ps.c, ps.mech, self.nbr, self.cnt, ps.h, ps.dim, nm.beta1, nm.beta2,
                             nm.artificial_pressure, self.nbar, self.w_dp, self.gravity, nm.damping,
                             nm.inertia_scaling, self.cs, self.acc, self.gnorm, self.particle_correction,
                             self.v_fixed_mask, self.A)
        return self.acc

    def synchronized_velocity(self, st: CoupledState) -> np.ndarray:
        """v at the integer time level, v^{n+1/2} + dt/2 a^{n+1}, for outputs and energies
        (the stored velocity lives at half steps)."""
        if st.step == 0 or self.last_dt is None:
            return st.v.copy()
        acc = self.accelerations(st)
        v = st.v + 0.5 * self.last_dt * acc
        if self.any_fixed_v:
            v[self.v_fixed_mask] = self.v_fixed[self.v_fixed_mask]
        return v

    def step(self, st: CoupledState, dt: float, heat_dt_max: float, force_heat: bool):
        self.last_dt = dt
        continuous = self.continuous_heat and dt <= heat_dt_max
        if continuous and st.heat_clock == 0.0:
            self.begin_heat_step(st.T)
        if self.v_schedule is not None:      # v^{n+1/2} at the step's midpoint time
            self.v_schedule.apply(self.v_fixed, st.t + 0.5 * dt)
        # state, neighbours and velocity BC are taken afresh: restore() and rebuild() rebind them
        leapfrog_step(st.solid_state(), self.material, (self.nbr, self.cnt), self.scheme,
                      (self.v_fixed_mask, self.v_fixed, self.any_fixed_v), dt, self.scratch, self.step_return)
        # the fused step added dt te_coef_i te_sum_i to T_i: book that energy
        self.ledger["thermoelastic_J"] += dt * float(np.dot(self.te_energy_weight, self.te_sum))
        st.t += dt
        st.step += 1
        # heat conduction: sub-cycled (heat limit < dt) or multi-rate (heat limit > dt)
        if continuous:
            # one forward-Euler heat step spread over the mechanical steps it spans: T at its
            # end is the stepped update's, without the jump (each jump is a thermal shock that
            # the dynamic solid overshoots, plastically where it yields)
            np.multiply(self.heat_rate, dt, out=self.work)   # (work: the heat steps' scratch, unused here)
            st.T += self.work
            self.ledger["boundary_J"] += dt * self.heat_power_in
            st.heat_clock += dt
            if force_heat or st.heat_clock + dt > heat_dt_max * (1 + 1e-9):
                st.heat_clock = 0.0
            return
        st.heat_clock += dt
        if st.heat_clock >= heat_dt_max * (1 - 1e-9) or force_heat:
            nsub = max(1, int(math.ceil(st.heat_clock / heat_dt_max - 1e-9)))
            self.heat_steps(st.T, st.heat_clock / nsub, nsub)
            st.heat_clock = 0.0

    def begin_heat_step(self, T: np.ndarray) -> None:
        """heat_coupling continuous: freeze dT/dt = A T + src and the held boundary power at
        the start of a heat step (held rows have no pairs and no source: their rate is 0)."""
        conduction_rate(T, self.nbr_h, self.cnt_h, self.a_heat, self.heat_rate)
        self.heat_rate += self.sources_rate
        self.heat_power_in = float(boundary_heat_power(T, self.nbr_h, self.cnt_h, self.a_heat,
                                                       self.heat_capacity_h, self.held_rows_h))
        self.heat_substeps += 1

    def heat_steps(self, T: np.ndarray, dt: float, nsteps: int) -> None:
        """``nsteps`` forward-Euler conduction steps of ``dt`` in place, their held-boundary
        energy booked in the ledger."""
        self.ledger["boundary_J"] += explicit_heat_steps_ledger(
            T, self.work, self.nbr_h, self.cnt_h, self.a_heat, self.sources_rate, dt, nsteps,
            self.heat_capacity_h, self.held_rows_h)
        self.heat_substeps += nsteps

    def thermal_energy(self, T: np.ndarray) -> float:
        """sum over free particles of m_i c_i T_i [J] (held particles are reservoirs)."""
        free = ~self.ps.fixed
        return float(np.sum(self.heat_capacity_h[free] * T[free]))

    def source_power(self) -> float:
        """Power of the heat sources [W] (their rates times the free particles' capacities)."""
        free = ~self.ps.fixed
        return float(np.sum(self.heat_capacity_h[free] * self.sources_rate[free]))

    def maybe_rebuild(self, st: CoupledState):
        ps = self.ps
        moved = np.max(np.linalg.norm(st.x - self.x_build, axis=1)) if ps.n else 0.0
        if not moved <= 0.5 * self.skin:      # (NaN too)
            self.check(st)       # a run going unstable stops here with its diagnostic, not in the search
            self.rebuild(st)
            return
        if self.numerics.heat_configuration == "reference":
            return
        moved_h = np.max(np.linalg.norm(st.x - self.x_heat, axis=1)) if ps.n else 0.0
        if not moved_h <= self.numerics.thermal_rebuild_tolerance * ps.dx:
            self.check(st)
            self.rebuild_heat(st)

    def check(self, st: CoupledState):
        ps = self.ps
        for name, arr in (("velocity", st.v), ("temperature", st.T), ("density", st.rho),
                          ("deviatoric stress", st.S)):
            bad = ~np.isfinite(arr.reshape(ps.n, -1)).all(axis=1)
            if bad.any():
                i = int(np.argmax(bad))
                raise InstabilityError(f"unstable at step {st.step} (t = {st.t:.6g} s): {name} is not finite "
                                       f"at particle {i}, position {np.round(st.x[i], 6).tolist()}; the last "
                                       f"good output is kept")
        c = sound_speed(ps, st.rho, self.numerics.inertia_scaling)
        speed = np.linalg.norm(st.v, axis=1)
        over = ps.mech & (speed > self.numerics.max_speed_factor * np.maximum(c, 1e-300))
        if over.any():
            with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
                i = int(np.argmax(np.where(over, speed / np.maximum(c, 1e-300), 0)))
            raise InstabilityError(
                f"unstable at step {st.step} (t = {st.t:.6g} s): runaway velocity {speed[i]:.3g} m/s at particle "
                f"{i}, position {np.round(st.x[i], 6).tolist()}, above {self.numerics.max_speed_factor:g} x the "
                f"sound speed {c[i]:.3g} m/s; reduce dt or raise the artificial viscosity; the last good "
                f"output is kept")
        if np.any(ps.mech & (st.rho <= 0)):
            i = int(np.argmax(ps.mech & (st.rho <= 0)))
            raise InstabilityError(f"unstable at step {st.step}: density {st.rho[i]:.3g} <= 0 at particle {i}")


# the system arrays a checkpoint keeps (saved as "runner_<name>", the keys of existing checkpoints)
SYSTEM_ARRAYS = ("nbr", "cnt", "nbr_h", "cnt_h", "a_heat", "x_build", "x_heat", "heat_rate")


def checkpoint_arrays(system: CoupledSystem, st: CoupledState) -> dict:
    out = {f"state_{k}": v for k, v in st.arrays().items()}
    out.update({f"runner_{k}": getattr(system, k) for k in SYSTEM_ARRAYS})
    return out


def state_meta(system: CoupledSystem, st: CoupledState) -> dict:
    """What both drivers' checkpoints keep of the clock, the system's counters and the ledger."""
    return {"t": st.t, "step": st.step, "heat_clock": st.heat_clock, "rebuilds": system.rebuilds,
            "heat_rebuilds": system.heat_rebuilds, "heat_substeps": system.heat_substeps,
            "ledger": dict(system.ledger)}


def restore_state(system: CoupledSystem, st: CoupledState, meta: dict, arrays: dict) -> None:
    """The coupled state's arrays ("state_<name>"), the clock, counters and ledger of
    ``state_meta`` (both drivers)."""
    for k in st.arrays():
        getattr(st, k)[...] = arrays[f"state_{k}"]
    st.t, st.step, st.heat_clock = meta["t"], meta["step"], meta["heat_clock"]
    system.rebuilds, system.heat_rebuilds = meta["rebuilds"], meta["heat_rebuilds"]
    system.heat_substeps = meta["heat_substeps"]
    system.ledger = dict(meta.get("ledger") or {"boundary_J": 0.0, "thermoelastic_J": 0.0})


def restore(system: CoupledSystem, st: CoupledState, meta: dict, arrays: dict) -> None:
    restore_state(system, st, meta, arrays)
    for k in SYSTEM_ARRAYS:
        if k == "heat_rate" and f"runner_{k}" not in arrays:   # a checkpoint from before heat_coupling
            continue
        setattr(system, k, arrays[f"runner_{k}"].copy())
    system.last_dt = meta["last_dt"]
    system.heat_power_in = float(meta.get("heat_power_in", 0.0))


def run_coupled(system: CoupledSystem, st: CoupledState, times: list[float], dt_user: float | None,
                cfl: float, force_dt: bool, on_output: Callable, on_progress: Callable | None = None,
                chunk: int = 50, where: str = "<scene>", resume: tuple[dict, dict] | None = None,
                on_checkpoint: Callable | None = None, frames_written: int = 0) -> dict:
    """March through ``times`` (outputs hit exactly). Returns statistics.

    Each output interval is split into equal steps fixed at the interval's start; a resumed
    run (``resume`` = checkpoint meta and arrays) continues inside the interval with the same
    step, so it reproduces an uninterrupted run bit for bit.
    """
    ps = system.ps
    heat_dt_max = system.dt_fraction * system.thermal_limit
    k0, done0, plan = 0, 0, None
    if resume is None:
        system.rebuild(st)
    else:
        meta, arrays = resume
        restore(system, st, meta, arrays)
        k0, done0, plan = meta["interval"], meta["done"], meta.get("plan")
    s_m = system.numerics.inertia_scaling
    limit0 = mechanical_limit(ps, st, cfl, s_m)
    if dt_user is not None and dt_user > limit0 and not force_dt and resume is None:
        raise StabilityLimitError(
            f"{where}: key 'time.dt': got {dt_user:g} s, above the mechanical stability limit "
            f"{limit0:.6g} s (c_s h/(c + |v|) with c_s = {cfl:g}); use dt <= {limit0:.6g}, 'auto', "
            f"or set time.force_dt: true to run it anyway")
    dts = []
    for k in range(k0, len(times)):
        t_out = times[k]
        if k > 0:
            if k == k0 and plan is not None:
                nsteps, dt = plan
            else:
                span = t_out - st.t
                dt_max = dt_user if dt_user is not None else mechanical_limit(ps, st, cfl, s_m)
                nsteps = int(math.ceil(span / dt_max * (1 - 1e-12)))
                dt = span / nsteps
            dts.append(dt)
            start = done0 if k == k0 else 0
            for s in range(start, nsteps):
                system.step(st, dt, heat_dt_max, force_heat=(s == nsteps - 1))
                if (s + 1) % chunk == 0 or s == nsteps - 1:
                    system.check(st)
                    system.maybe_rebuild(st)
                    if on_progress is not None:
                        on_progress(st.t)
                    if on_checkpoint is not None and s < nsteps - 1:
                        on_checkpoint(_meta(system, st, k, s + 1, (nsteps, dt)), checkpoint_arrays(system, st),
                                      False)
            st.t = t_out        # the output time exactly (not the sum of the steps)
        if k < frames_written:
            continue
        on_output(k, t_out, st)
        if on_checkpoint is not None:
            on_checkpoint(_meta(system, st, k + 1, 0, None), checkpoint_arrays(system, st), True)
    return {"steps": st.step, "dt_min_s": min(dts) if dts else None, "dt_max_s": max(dts) if dts else None,
            "mechanical_limit_s": limit0, "heat_dt_max_s": heat_dt_max,
            "heat_substeps": system.heat_substeps, "neighbour_rebuilds": system.rebuilds,
            "heat_operator_rebuilds": system.heat_rebuilds}


def _meta(system: CoupledSystem, st: CoupledState, interval: int, done: int, plan) -> dict:
    return {**state_meta(system, st), "interval": interval, "done": done,
            "plan": list(plan) if plan is not None else None, "last_dt": system.last_dt,
            "heat_power_in": system.heat_power_in}
