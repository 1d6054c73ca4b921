"""Minimum-fuel energy management by dynamic programming, global on a stated grid.

The thesis (Rajput 2023, sec. 3.2) solved the mode choice and torque split
over US06 as a mixed-integer nonlinear program with a local solver (Knitro).
Here the same decision -- clutch state, engine on/off and torque split at
every step -- is solved globally on a grid by dynamic programming:

1. :mod:`hevpg_modes.candidates` grids each operating mode's free controls
   at every step, evaluates fuel rate and battery power, and keeps the Pareto
   front of (fuel rate, battery power) per (step, operating mode);
2. a backward pass computes the cost-to-go ``V_k(SoC, mode)`` on a SoC grid
   (linear interpolation; the lower *boundary line* of Sundström et al. is
   added to the grid so that the final-SoC constraint is met exactly);
3. a forward pass from the initial SoC re-optimises every step against the
   interpolated cost-to-go at the *actual* (continuous) SoC, so the state
   never drifts onto the grid.

The state is ``(SoC, current operating mode)``; the operating mode is the
clutch state together with engine on/off.  See ``docs/dp.md`` for the
method, the grids, the final-SoC options and the treatment of demand beyond
the powertrain's capability.

References
----------
.. [1] D. Rajput, "Optimal Transmission System for Energy-Efficient Hybrid
   Electrified Powertrains", PhD thesis, Coventry University, 2023,
   eq. 3.70-3.74 and Appendix A (cost, shift penalty, equivalent fuel).
.. [2] O. Sundström, D. Ambühl, L. Guzzella, "On implementation of dynamic
   programming for optimal control problems with final state constraints",
   Oil & Gas Science and Technology 65(1), 2010 (the boundary-line method).
.. [3] R. Bellman, "Dynamic Programming", Princeton University Press, 1957.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cache

import numpy as np
import pandas as pd

from .accounting import (
    CHARGE_DISCHARGE_FACTOR,
    EQUIVALENT_ENGINE_EFFICIENCY,
    FUEL_DENSITY_G_L,
    FUEL_LHV_J_KG,
    battery_energy_j,
    equivalence_g_per_j,
    equivalent_fuel_g,
)
from .candidates import (
    CANDIDATE_FIELDS,
    CandidateSet,
    ControlGrid,
    OperatingMode,
    generate_candidates,
    operating_modes,
    resolve_grid,
    step_demand,
)
from .errors import DPOptionError, InfeasibleCycleError

__all__ = [
    "run_dp",
    "DPResult",
    "equivalent_fuel_g",
    "battery_energy_j",
    "modes_for",
    "SOC_FINAL_OPTIONS",
    "EQUIVALENT_ENGINE_EFFICIENCY",
    "CHARGE_DISCHARGE_FACTOR",
    "FUEL_LHV_J_KG",
    "FUEL_DENSITY_G_L",
    "THESIS_BETA",
    "SHIFT_GAMMA",
    "FRAME_COLUMNS",
    "DPOptionError",
]

#: Final-SoC treatments (``docs/dp.md``).
SOC_FINAL_OPTIONS = ("sustain", "free", "thesis")
#: Weights (fuel, shift, SoC deviation) of the thesis's objective (eq. 3.70).
THESIS_BETA = (0.5, 0.1, 0.4)
#: The thesis divides the fuel rate by this in its objective (Appendix A).
THESIS_FUEL_SCALE = 190.0
#: Shift-penalty gain γ of ``ṡ = ½ δ γ (I_e Δω_e² + I_mg1 Δω_mg1²)`` (eq. 3.73).
SHIFT_GAMMA = 0.02
# Cost added to every change of operating mode so that exact ties keep the
# current mode (deterministic, no chattering between equivalent modes).
_TIE_COST = 1e-9
# SoC tolerance of the boundary line and the window (1e-10 of 27 kWh = 0.01 J).
_SOC_TOL = 1e-10

#: Columns of :attr:`DPResult.frame`, the input of the forward simulation.
FRAME_COLUMNS = (
    "time_s",
    "speed_m_s",
    "acceleration_m_s2",
    "output_speed_rad_s",
    "output_torque_demand_nm",
    "output_torque_nm",
    "brake_torque_nm",
    "shortfall_nm",
    "clutch_state",
    "mode_type",
    "mode_name",
    "engine_on",
    "engine_speed_rad_s",
    "engine_torque_nm",
    "mg1_speed_rad_s",
    "mg1_torque_nm",
    "mg2_speed_rad_s",
    "mg2_torque_nm",
    "mg1_power_w",
    "mg2_power_w",
    "battery_power_w",
    "soc",
    "soc_end",
    "fuel_rate_g_s",
    "wheel_power_w",
    "feasible",
)




# ------------------------------------------------------------------ caching
def modes_for(topology) -> list[OperatingMode]:
    """Operating modes of a topology, classified once per topology.

    Parameters
    ----------
    topology : Topology or str
        The topology, or a preset name / file path for :func:`load_topology`.

    Returns
    -------
    list of OperatingMode
        The cached list (shared between calls: do not modify it).
    """
    from .topology import Topology, load_topology

    if not isinstance(topology, Topology):
        topology = load_topology(topology)
    return _cached_modes(topology)


@cache
def _cached_modes(topology) -> list[OperatingMode]:
    return operating_modes(topology)


# ------------------------------------------------------------------ result
@dataclass(frozen=True)
class DPResult:
    """Result of one DP run.

    Attributes
    ----------
    frame : pandas.DataFrame
        One row per step ``k -> k+1`` (columns :data:`FRAME_COLUMNS`; row
        ``k`` starts at ``time_s[k]``, ``speed_m_s`` is the step mean speed,
        ``soc`` the SoC at the start of the step, ``soc_end`` at its end).
    totals : dict
        The ``hevpg dp --json`` object.
    candidates : CandidateSet
        The per-step candidate sets the DP optimised over.
    modes : list of OperatingMode
    value : numpy.ndarray
        Cost-to-go, shape (n_steps + 1, n_soc, n_modes), on the SoC grids.
    soc_grid : numpy.ndarray
        SoC grid of each step, shape (n_steps + 1, n_rows): ``lower_k + j ds``
        and, when it falls between rows, ``upper_k`` itself (NaN beyond).
    boundary_soc : numpy.ndarray
        Lower boundary line (lowest SoC from which the constraints can still
        be met), shape (n_steps + 1,).
    band_lower, band_upper : numpy.ndarray
        Edges of the SoC grid at each step (the boundary line or the band
        around the Lagrangian trajectory; the window's top).
    """

    frame: pd.DataFrame
    totals: dict
    candidates: CandidateSet = field(repr=False)
    modes: list = field(repr=False)
    value: np.ndarray = field(repr=False)
    soc_grid: np.ndarray = field(repr=False)
    boundary_soc: np.ndarray = field(repr=False)
    band_lower: np.ndarray = field(repr=False, default=None)
    band_upper: np.ndarray = field(repr=False, default=None)

    def to_frame(self) -> pd.DataFrame:
        """The per-step DataFrame (a copy)."""
        return self.frame.copy()

    def to_dict(self) -> dict:
        """The totals (JSON-ready)."""
        return dict(self.totals)

    @property
    def infeasible(self) -> list[dict]:
        """Steps not met as demanded: time, shortfall and reason."""
        return list(self.totals["infeasible"])


# ------------------------------------------------------------------ DP core
#: Finite stand-in for an infinite cost-to-go (keeps the arithmetic free of inf - inf).
BIG = 1e30
#: Costs above this are infeasible.
INFEASIBLE_COST = 1e20
# Landing positions this close to a grid point (in grid spacings) are snapped onto it.
_SNAP = 1e-9


@dataclass
class _Steps:
    """Candidates of all modes at every step, side by side (mode-major columns).

    Column ``j`` of every array belongs to operating mode ``mode[j]``; the
    first column of each mode is always *included* (a dummy with infinite
    fuel where the mode has no candidate), so every mode owns at least one
    column of every step.
    """

    mode: np.ndarray  # (W,) operating mode of each column
    col: np.ndarray  # (W,) column within the mode's own candidate arrays
    fuel: np.ndarray  # (n, W) [g/s], inf = no candidate
    power: np.ndarray  # (n, W) [W]
    w_e: np.ndarray  # (n, W) engine speed [rad/s]
    w_g: np.ndarray  # (n, W) MG1 speed [rad/s]
    include: np.ndarray  # (n, W) bool: real candidates and the per-mode dummies
    clip_ok: np.ndarray  # (n, W) bool: overflow above the top SoC may be dissipated
    engine_on: np.ndarray  # (M,) bool


def _side_by_side(cs: CandidateSet) -> _Steps:
    modes, cols = [], []
    fuel, power, w_e, w_g = [], [], [], []
    first = []
    for mi, mc in enumerate(cs.modes):
        width = mc.width
        modes.append(np.full(width, mi))
        cols.append(np.arange(width))
        fuel.append(mc.data["fuel_rate_g_s"])
        power.append(mc.data["battery_power_w"])
        w_e.append(mc.data["engine_speed_rad_s"])
        w_g.append(mc.data["mg1_speed_rad_s"])
        f = np.zeros(width, dtype=bool)
        f[0] = True
        first.append(f)
    fuel = np.concatenate(fuel, axis=1)
    power = np.concatenate(power, axis=1)
    include = np.isfinite(fuel) | np.concatenate(first)[None, :]
    power = np.where(np.isfinite(fuel), power, 0.0)
    engine_on = np.array([mc.mode.engine_on for mc in cs.modes])
    mode = np.concatenate(modes)
    clip_ok = cs.info.braking[:, None] & ~engine_on[mode][None, :]
    return _Steps(mode, np.concatenate(cols), fuel, power, np.concatenate(w_e, axis=1),
                  np.concatenate(w_g, axis=1), include, clip_ok, engine_on)


def _shift_penalty(w_e_new, w_g_new, ref_e, ref_g, inertia_e, inertia_g):
    """Thesis ``½ γ (I_e Δω_e² + I_mg1 Δω_mg1²)`` [J] for a change of mode.

    A speed left free by the old mode (NaN reference) is taken as matched to
    the new one (the free speed can be moved there before the shift); an
    unknown new speed (idle machine) books nothing.
    """
    de = np.nan_to_num(w_e_new - ref_e)
    dg = np.nan_to_num(w_g_new - ref_g)
    return 0.5 * SHIFT_GAMMA * (inertia_e * de * de + inertia_g * dg * dg)


def _soc_change(battery, soc, power, dt):
    """SoC change (state-independent fast path for the energy-counting battery)."""
    from .components.battery import EnergyCountingBattery

    if type(battery) is EnergyCountingBattery:
        return -power * (dt / battery.capacity_j)
    return battery.soc_change(soc, power, dt)


def _boundary_line(st: _Steps, battery, dt, soc_low_end, soc_min):
    """Lowest SoC at each step from which the lower constraints can still be met.

    ``b_N`` is the lower final-SoC bound; ``b_k`` solves
    ``b_k + ΔSoC(b_k, P_min,k) = b_{k+1}`` with ``P_min,k`` the most charging
    candidate of step ``k`` (fixed-point iteration; exact at once for an
    energy-counting battery), and is at least ``soc_min``.

    References: Sundström, Ambühl, Guzzella (2010).
    """
    n = st.fuel.shape[0]
    finite = np.isfinite(st.fuel)
    p_min = np.where(finite, st.power, np.inf).min(axis=1)
    p_min = np.where(np.isfinite(p_min), p_min, 0.0)
    b = np.empty(n + 1)
    b[n] = max(soc_low_end, soc_min)
    for k in range(n - 1, -1, -1):
        s = b[k + 1]
        for _ in range(8):
            s_new = b[k + 1] - float(_soc_change(battery, s, p_min[k], dt))
            if not np.isfinite(s_new):
                break
            done = abs(s_new - s) < 1e-15
            s = s_new
            if done:
                break
        b[k] = max(s, soc_min)
    return b


def _thesis_rate(fuel, power):
    """The thesis's ``ṁ = ṁ_engine + ṁ_eqv`` [g/s] (equivalent fuel only when discharging)."""
    eqv = np.maximum(power, 0.0) * CHARGE_DISCHARGE_FACTOR / (EQUIVALENT_ENGINE_EFFICIENCY * FUEL_LHV_J_KG) * 1e3
    return fuel + eqv


def _candidate_cost(objective, fuel, power, dt):
    """Stage cost of each candidate, without the state-only terms."""
    if objective == "thesis":
        return THESIS_BETA[0] * _thesis_rate(fuel, power) * dt / THESIS_FUEL_SCALE
    return fuel * dt


def _state_cost(objective, soc, soc0):
    """State-only stage cost (the thesis's ``β_soc (SoC_0 - SoC_k)²``)."""
    if objective == "thesis":
        return THESIS_BETA[2] * (soc0 - soc) ** 2
    return np.zeros_like(np.asarray(soc, dtype=float))


def _penalty_scale(objective) -> float:
    """Cost units per joule of the shift penalty ṡ."""
    if objective == "thesis":
        return THESIS_BETA[1]
    # Fuel objectives: ṡ counted as fuel at the equivalent engine efficiency [g/J].
    return 1e3 / (EQUIVALENT_ENGINE_EFFICIENCY * FUEL_LHV_J_KG)


def _interp(Vpad: np.ndarray, M: int, pos: np.ndarray, mode: np.ndarray, last: int, top_frac: float) -> np.ndarray:
    """Cost-to-go at grid positions ``pos`` (in uniform grid spacings) of the candidates' modes.

    Rows ``0..last`` of the grid are uniform (``b + j ds``); when the window's
    top lies between grid points, row ``last + 1`` is the window's top
    itself, ``top_frac`` spacings above row ``last`` (``top_frac = 0``: no
    such row).  ``Vpad`` has a row of :data:`BIG` after the last valid row.
    Positions below 0 (under the boundary line) or above the window are
    infeasible.
    """
    if top_frac > 0.0:
        over = pos > last
        pos = np.where(over, last + (pos - last) / top_frac, pos)
        top = last + 1
    else:
        top = last
    r = np.rint(pos)
    pos = np.where(np.abs(pos - r) < _SNAP, r, pos)
    bad = ~((pos >= 0.0) & (pos <= top))
    pos = np.where(bad, 0.0, pos)
    i = pos.astype(np.int64)
    w = pos - i
    flat = i * M + mode
    Vf = Vpad.ravel()
    v0 = Vf[flat]
    v1 = Vf[flat + M]
    val = v0 + w * (v1 - v0)
    val[bad] = BIG
    return val


def run_dp(
    topology,
    cycle,
    powertrain=None,
    soc_final: str = "sustain",
    grid: str | ControlGrid = "default",
    *,
    soc_target: float | None = None,
    shift_penalty: bool | None = None,
    shift_cost_g: float = 0.0,
    reduce: bool = True,
    candidates: CandidateSet | None = None,
    strict: bool = False,
    repeat: int = 1,
) -> DPResult:
    """Globally optimal (on the grid) mode, engine on/off and torque split over a cycle.

    Parameters
    ----------
    topology : Topology or str
        A topology or a preset name / file path.
    cycle : DriveCycle or str
        A cycle or a bundled cycle name / CSV path.
    powertrain : Powertrain, optional
        Default: the bundled thesis vehicle.
    soc_final : {"sustain", "free", "thesis"}
        ``sustain``: minimise engine fuel subject to ``SoC_end >= soc_target``
        (default ``SoC_0``), with the boundary line; ``free``: minimise
        engine fuel plus the equivalent fuel of the net SoC drop (the
        thesis's accounting); ``thesis``: the thesis's weighted objective
        ``Σ 0.5 ṁ/190 + 0.1 ṡ + 0.4 (SoC_0 - SoC_k)²``.
    grid : {"coarse", "default", "fine"} or ControlGrid
    soc_target : float, optional
        Lower bound on the final SoC for ``sustain`` (default: initial SoC).
    shift_penalty : bool, optional
        Add the thesis's ``½ δ γ (I_e Δω_e² + I_mg1 Δω_mg1²)`` at each change
        of operating mode.  Default: on for ``thesis``, off otherwise.  In
        the fuel objectives it is counted as fuel at 35% efficiency.
    shift_cost_g : float [g]
        Fixed cost per change of operating mode (fuel objectives), or in
        objective units for ``thesis``.
    reduce : bool
        Pareto-reduce the candidates (``False``: the straightforward DP over
        every feasible grid point; same result, slower).
    candidates : CandidateSet, optional
        Reuse candidates computed earlier for the same topology, cycle,
        powertrain and grid.
    strict : bool
        Raise :class:`InfeasibleCycleError` if any step cannot be met as
        demanded (default: deliver what is possible and report it).
    repeat : int
        Drive the cycle this many times back to back.

    Returns
    -------
    DPResult

    Raises
    ------
    DPOptionError
        Unknown ``soc_final`` or bad options.
    InfeasibleCycleError
        No control sequence meets the SoC constraints (e.g. charge
        sustaining is impossible), or ``strict`` and some step falls short.
    """
    from .components.battery import EnergyCountingBattery
    from .components.params import load_powertrain
    from .cycles import DriveCycle, load_cycle
    from .topology import Topology, load_topology

    t_start = time.perf_counter()
    if soc_final not in SOC_FINAL_OPTIONS:
        raise DPOptionError(f"unknown soc_final {soc_final!r}; valid options: {', '.join(SOC_FINAL_OPTIONS)}")
    if isinstance(repeat, bool) or not isinstance(repeat, (int, np.integer)) or repeat < 1:
        raise DPOptionError(f"repeat must be a positive integer, got {repeat!r}")
    if not isinstance(topology, Topology):
        topology = load_topology(topology)
    if not isinstance(cycle, DriveCycle):
        cycle = load_cycle(cycle)
    if repeat != 1:
        cycle = cycle.repeat(int(repeat))
    if powertrain is None:
        powertrain = load_powertrain()
    grid = resolve_grid(grid)
    if not (shift_cost_g >= 0) or not np.isfinite(shift_cost_g):
        raise DPOptionError(f"shift_cost_g must be a finite number >= 0, got {shift_cost_g!r}")
    if shift_penalty is None:
        shift_penalty = soc_final == "thesis"
    battery = powertrain.battery
    soc0 = float(powertrain.initial_soc)
    if soc_target is None:
        soc_target = soc0
    if soc_final == "sustain" and not (battery.soc_min <= soc_target <= battery.soc_max):
        raise DPOptionError(
            f"soc_target {soc_target!r} must lie in the battery window [{battery.soc_min}, {battery.soc_max}]"
        )
    modes = modes_for(topology)
    if not modes:
        raise InfeasibleCycleError(f"topology {topology.name!r} has no operating mode that can drive the output")
    t0 = time.perf_counter()
    if candidates is None:
        demand = step_demand(cycle, powertrain)
        candidates = generate_candidates(modes, powertrain, demand, grid, reduce=reduce,
                                         both_fronts=(soc_final == "thesis"))
        t_cand = time.perf_counter() - t0
    else:
        if candidates.n_steps != cycle.n_steps:
            raise DPOptionError(
                f"candidates cover {candidates.n_steps} steps but the cycle has {cycle.n_steps}"
            )
        if len(candidates.modes) != len(modes):
            raise DPOptionError("candidates were generated for another topology")
        t_cand = 0.0
    info = candidates.info
    if strict and (info.shortfall_nm > 0).any():
        k = int(np.flatnonzero(info.shortfall_nm > 0)[0])
        raise InfeasibleCycleError(
            f"{topology.name} cannot follow {cycle.name}: {(info.shortfall_nm > 0).sum()} step(s) fall short, "
            f"first at t = {candidates.demand.time_s[k]:g} s ({info.reason[k]})"
        )
    demand = candidates.demand
    dt = demand.dt_s
    st = _side_by_side(candidates)
    n = st.fuel.shape[0]
    M = len(modes)

    # ---- boundary line: lowest SoC from which the lower constraints can still be met
    low_end = soc_target if soc_final == "sustain" else battery.soc_min
    b = _boundary_line(st, battery, dt, low_end, battery.soc_min)
    if b[0] > soc0 + 1e-12 or np.any(b > battery.soc_max + 1e-12):
        over = np.flatnonzero(b > battery.soc_max + 1e-12)
        k = int(over[-1]) if over.size else 0
        raise InfeasibleCycleError(
            f"{topology.name} on {cycle.name}: the SoC constraints cannot be met: charging as hard as the "
            f"powertrain can from SoC_0 = {soc0:.4f} does not reach the final bound {low_end:.4f} "
            f"(boundary line at t = {demand.time_s[min(k, n - 1)]:g} s: SoC {b[k]:.4f})"
        )
    finite = np.isfinite(st.fuel)
    fuel_cost = np.where(finite, _candidate_cost(soc_final, np.where(finite, st.fuel, 0.0), st.power, dt), np.inf)
    state_independent = type(battery) is EnergyCountingBattery
    # SoC change of each candidate (exact for an energy-counting battery; at SoC_0 otherwise).
    dsoc = np.where(finite, _soc_change(battery, soc0, st.power, dt), 0.0)

    # ---- Lagrangian relaxation: a certified lower bound and the centre of the SoC band
    lag = _lagrangian(fuel_cost, dsoc, soc0, soc_final, soc_target, battery, state_independent)
    band = grid.soc_band
    context = dict(st=st, fuel_cost=fuel_cost, battery=battery, dt=dt, soc0=soc0, soc_final=soc_final, M=M,
                   shift_penalty=shift_penalty, shift_cost_g=shift_cost_g, powertrain=powertrain,
                   candidates=candidates, state_independent=state_independent, dsoc=dsoc)
    widened = 0
    while True:
        lower, upper, ds = _soc_band(b, lag["centre"], band, battery, grid)
        sol = _solve_on_band(context, lower, upper, ds, topology, cycle)
        if band is None:
            break
        s = sol["soc"]
        tight_low = (lower > b + 1e-12) & (s - lower < 2.0 * ds)
        tight_high = (upper < battery.soc_max - 1e-12) & (upper - s < 2.0 * ds)
        if not (tight_low.any() or tight_high.any()):
            break
        widened += 1
        band = band * 3.0
        if band >= battery.soc_max - battery.soc_min:
            band = None
    soc, chosen_mode, chosen_col, objective = sol["soc"], sol["mode"], sol["col"], sol["objective"]
    t_back, t_fwd = sol["t_back"], sol["t_fwd"]

    frame = _build_frame(candidates, modes, chosen_mode, chosen_col, soc)
    totals = _totals(frame, topology, cycle, powertrain, candidates, soc, soc_final, grid, objective,
                     shift_penalty, shift_cost_g, reduce)
    lb = lag["lower_bound"]
    totals["lower_bound"] = lb
    totals["optimality_gap_pct"] = (float((objective - lb) / abs(lb) * 100.0)
                                    if lb is not None and abs(lb) > 0 else None)
    totals["soc_grid"] = {"step": float(ds), "band": None if band is None else float(band),
                          "rows_max": int(np.max(sol["top"]) + 1), "widened": widened}
    totals["runtime_s"] = time.perf_counter() - t_start
    totals["timing_s"] = {"candidates": t_cand, "dp": t_back + t_fwd, "backward": t_back, "forward": t_fwd}
    return DPResult(frame, totals, candidates, modes, sol["V"], sol["grids"], b, lower, upper)


def _lagrangian(cost, dsoc, soc0, soc_final, soc_target, battery, exact):
    """Lagrangian relaxation of the final-SoC condition (the SoC window relaxed).

    For an energy-counting battery the SoC is a sum of per-step changes, so
    for any multiplier ``μ >= 0`` ``Σ_k min_c [cost_c - μ ΔSoC_c] - μ (SoC_0 -
    SoC_target)`` is a lower bound on the sustain problem (weak duality), and
    with ``μ = λ_eq E`` the free-SoC objective itself separates (its value is
    then exact when the window does not bind).  ``μ`` is found by bisection on
    the subgradient; the per-step minimisers at the feasible side give the
    SoC trajectory that centres the DP's SoC band.

    Returns
    -------
    dict
        ``mu``, ``lower_bound`` (None when not certified: thesis objective or a
        SoC-dependent battery), ``centre`` (SoC trajectory, n+1).
    """
    n = cost.shape[0]
    finite = np.isfinite(cost)
    big_cost = np.where(finite, cost, np.inf)

    def solve(mu):
        c = big_cost - mu * dsoc
        j = np.argmin(c, axis=1)
        r = np.arange(n)
        return float(np.sum(c[r, j])), dsoc[r, j]

    def centre_of(d):
        return np.concatenate([[soc0], soc0 + np.cumsum(d)])

    if soc_final == "free":
        mu = equivalence_g_per_j(battery, soc0) * battery_energy_j(1.0, 0.0, battery)
        value, d = solve(mu)
        return {"mu": mu, "lower_bound": value if exact else None, "centre": centre_of(d)}
    if soc_final == "thesis":
        # Centre: the thesis's own (fuel + discharge-equivalent) rate, SoC free.
        mu = 0.0
        value, d = solve(mu)
        return {"mu": mu, "lower_bound": None, "centre": centre_of(d)}
    budget = soc0 - soc_target  # allowed net SoC drop
    value0, d0 = solve(0.0)
    if -np.sum(d0) <= budget:
        return {"mu": 0.0, "lower_bound": value0 if exact else None, "centre": centre_of(d0)}
    lo, hi = 0.0, 1.0e3
    while -np.sum(solve(hi)[1]) > budget and hi < 1e15:
        lo, hi = hi, hi * 4.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if -np.sum(solve(mid)[1]) > budget:
            lo = mid
        else:
            hi = mid
    v_lo, _ = solve(lo)
    v_hi, d_hi = solve(hi)
    bound = max(v_lo - lo * budget, v_hi - hi * budget)
    return {"mu": hi, "lower_bound": bound if exact else None, "centre": centre_of(d_hi)}


def _soc_band(b, centre, band, battery, grid):
    """Lower and upper edges of the SoC grid at each step, and the spacing."""
    if band is None:
        lower = b.copy()
        upper = np.full(b.shape, battery.soc_max)
    else:
        c = np.clip(centre, battery.soc_min, battery.soc_max)
        lower = np.maximum(b, c - band)
        upper = np.minimum(battery.soc_max, np.maximum(c + band, lower))
    ds = float(grid.soc_step)
    width = float(np.max(upper - lower))
    if width / ds + 1 > grid.max_soc_rows:
        ds = width / (grid.max_soc_rows - 1)
    return lower, upper, ds


def _solve_on_band(ctx, lower, upper, ds, topology, cycle) -> dict:
    """Backward pass on the SoC grids ``lower_k + j ds`` (plus ``upper_k``), then the forward pass."""
    st = ctx["st"]
    fuel_cost = ctx["fuel_cost"]
    battery = ctx["battery"]
    dt = ctx["dt"]
    soc0 = ctx["soc0"]
    soc_final = ctx["soc_final"]
    M = ctx["M"]
    shift_penalty = ctx["shift_penalty"]
    cs = ctx["candidates"]
    powertrain = ctx["powertrain"]
    state_independent = ctx["state_independent"]
    demand = cs.demand
    n = st.fuel.shape[0]
    t0 = time.perf_counter()
    # Uniform rows 0..last_k from the lower edge, plus the upper edge as row last_k + 1
    # when it falls between rows (a narrower top cell).
    last = np.floor((upper - lower) / ds + _SNAP).astype(np.int64)
    top_frac = (upper - (lower + last * ds)) / ds
    top_frac = np.where(top_frac > 1e-9, top_frac, 0.0)
    top = last + (top_frac > 0)
    n_rows = int(top.max()) + 1
    grids = lower[:, None] + np.arange(n_rows)[None, :] * ds
    grids[np.arange(n_rows)[None, :] > top[:, None]] = np.nan
    has_top = top_frac > 0
    grids[has_top, last[has_top] + 1] = upper[has_top]

    shift_x = None
    if state_independent:
        # Row j of step k lands at position j + shift_x (in spacings) on the grid of step k+1.
        shift_x = (lower[:-1, None] + ctx["dsoc"] - lower[1:, None]) / ds

    V = np.full((n + 1, n_rows + 1, M), BIG)
    grid_n = grids[n, : top[n] + 1]
    if soc_final == "sustain":
        term = np.zeros(grid_n.size)
    elif soc_final == "free":
        term = np.array([equivalent_fuel_g(soc0, x, battery) for x in grid_n])
    else:
        term = _state_cost("thesis", grid_n, soc0)
    V[n, : grid_n.size] = term[:, None]

    pen_scale = _penalty_scale(soc_final)
    I_e = float(powertrain.engine.inertia_kg_m2)
    I_g = float(powertrain.mg1.inertia_kg_m2)
    ref_e = np.stack([mc.reference_speed["engine"] for mc in cs.modes], axis=1)  # (n, M)
    ref_g = np.stack([mc.reference_speed["mg1"] for mc in cs.modes], axis=1)
    switch_cost = ctx["shift_cost_g"] + _TIE_COST
    switch = (1.0 - np.eye(M)) * switch_cost  # [old, new]

    def transition(k, soc_rows, row_pos, cols):
        """Stage + cost-to-go (Q, C) of the candidates ``cols`` of step k from SoC ``soc_rows``."""
        mode = st.mode[cols]
        if row_pos is not None:
            pos = row_pos[:, None] + shift_x[k, cols][None, :]
        else:
            power = st.power[k, cols]
            s_next = soc_rows[:, None] + _soc_change(battery, soc_rows[:, None], power[None, :], dt)
            pos = (s_next - lower[k + 1]) / ds
        clip = st.clip_ok[k, cols]
        if clip.any():
            # Regeneration beyond the top goes to the friction brakes.
            pos = np.where(clip[None, :], np.minimum(pos, float(last[k + 1]) + top_frac[k + 1]), pos)
        pos = np.where(np.isfinite(pos), pos, -1.0)
        val = _interp(V[k + 1], M, pos, mode[None, :], int(last[k + 1]), float(top_frac[k + 1]))
        return fuel_cost[k, cols][None, :] + val

    def starts_of(cols):
        m = st.mode[cols]
        return np.flatnonzero(np.r_[True, m[1:] != m[:-1]])

    def values(k, total, cols, q):
        """Minimise over new modes (and the shift terms) for every old mode: (Q, M)."""
        best_new = np.minimum.reduceat(total, starts_of(cols), axis=1)  # (Q, M)
        if not shift_penalty:
            # Staying costs nothing extra, any change the same fixed cost.
            return np.minimum(best_new, best_new.min(axis=1, keepdims=True) + switch_cost)
        vals = np.empty((q, M))
        groups: dict = {}
        for m_old in range(M):
            key = tuple(np.nan_to_num(np.array([ref_e[k, m_old], ref_g[k, m_old]]), nan=np.inf))
            groups.setdefault(key, []).append(m_old)
        starts = starts_of(cols)
        for olds in groups.values():
            pen = pen_scale * _shift_penalty(st.w_e[k, cols], st.w_g[k, cols], ref_e[k, olds[0]],
                                             ref_g[k, olds[0]], I_e, I_g)
            best_pen = np.minimum.reduceat(total + pen[None, :], starts, axis=1)
            for m_old in olds:
                cand = best_pen + switch[m_old][None, :]
                cand[:, m_old] = best_new[:, m_old]
                vals[:, m_old] = cand.min(axis=1)
        return vals

    def transition_uniform(k, q_u, cols):
        """Fast path of :func:`transition` for the uniform rows 0..q_u-1 (state-independent
        SoC change, no clipping): each candidate moves every row by the same shift, so
        its cell offset and weight are per candidate and one padded gather suffices."""
        x = shift_x[k, cols]
        r = np.rint(x)
        x = np.where(np.abs(x - r) < _SNAP, r, x)
        o = np.floor(x).astype(np.int64)
        w = x - o
        lo_pad = max(0, -int(o.min())) + 1
        hi_pad = max(0, int(o.max())) + 2
        Vn = V[k + 1]
        nv = Vn.shape[0]
        Vp = np.full((lo_pad + nv + hi_pad, M), BIG)
        Vp[lo_pad: lo_pad + nv] = Vn
        L = int(last[k + 1])
        tf = float(top_frac[k + 1])
        if tf == 0.0:
            Vp[lo_pad + L + 1:] = BIG  # nothing above the top row
        mode = st.mode[cols]
        base = (o + lo_pad) * M + mode
        flat = (np.arange(q_u) * M)[:, None] + base[None, :]
        Vf = Vp.ravel()
        v0 = Vf[flat]
        v1 = Vf[flat + M]
        val = v0 + w[None, :] * (v1 - v0)
        if tf > 0.0:
            # Row L+1 of step k+1 is the window's (or band's) top, tf spacings above row L:
            # rescale the weight in that cell, and nothing lands beyond it.
            j = L - o
            sel = np.flatnonzero((j >= 0) & (j < q_u))
            if sel.size:
                wj = w[sel] / tf
                a = Vn[L, mode[sel]]
                bb = Vn[L + 1, mode[sel]]
                val[j[sel], sel] = np.where(wj <= 1.0 + _SNAP, a + np.minimum(wj, 1.0) * (bb - a), BIG)
            j = L + 1 - o
            sel = np.flatnonzero((j >= 0) & (j < q_u))
            if sel.size:
                val[j[sel], sel] = BIG
        return fuel_cost[k, cols][None, :] + val

    for k in range(n - 1, -1, -1):
        q = int(top[k]) + 1
        soc_rows = grids[k, :q]
        cols = np.flatnonzero(st.include[k])
        if state_independent:
            q_u = int(last[k]) + 1  # uniform rows; a top row (if any) goes the general way
            clip = st.clip_ok[k, cols]
            if q == q_u and not clip.any():
                vals = values(k, transition_uniform(k, q_u, cols), cols, q)
                vals = vals + _state_cost(soc_final, soc_rows, soc0)[:, None]
                V[k, :q] = np.minimum(vals, BIG)
                continue
            total = np.empty((q, cols.size))
            plain = ~clip
            total[:q_u, plain] = transition_uniform(k, q_u, cols[plain])
            if clip.any():
                row_pos = (soc_rows[:q_u] - lower[k]) / ds
                total[:q_u, clip] = transition(k, soc_rows[:q_u], row_pos, cols[clip])
            if q > q_u:
                total[q_u:] = transition(k, soc_rows[q_u:], (soc_rows[q_u:] - lower[k]) / ds, cols)
        else:
            total = transition(k, soc_rows, None, cols)
        vals = values(k, total, cols, q)
        vals = vals + _state_cost(soc_final, soc_rows, soc0)[:, None]
        V[k, :q] = np.minimum(vals, BIG)
    t_back = time.perf_counter() - t0

    # ---- forward pass: re-optimise at the actual SoC
    t1 = time.perf_counter()
    soc = np.empty(n + 1)
    soc[0] = soc0
    chosen_mode = np.empty(n, dtype=int)
    chosen_col = np.empty(n, dtype=int)
    m_prev = -1
    objective = 0.0
    for k in range(n):
        cols = np.flatnonzero(st.include[k])
        total = transition(k, np.array([soc[k]]), None, cols)[0]
        if m_prev >= 0:
            total = total + switch[m_prev][st.mode[cols]]
            if shift_penalty:
                pen = pen_scale * _shift_penalty(st.w_e[k, cols], st.w_g[k, cols], ref_e[k, m_prev],
                                                 ref_g[k, m_prev], I_e, I_g)
                total = total + np.where(st.mode[cols] != m_prev, pen, 0.0)
        j = int(np.argmin(total))
        if not total[j] < INFEASIBLE_COST:
            raise InfeasibleCycleError(
                f"{topology.name} on {cycle.name}: no admissible control at t = {demand.time_s[k]:g} s "
                f"from SoC {soc[k]:.4f} (the SoC window [{battery.soc_min}, {battery.soc_max}] or the final-SoC "
                f"bound cannot be respected)"
            )
        c = cols[j]
        s_next = soc[k] + float(_soc_change(battery, soc[k], st.power[k, c], dt))
        if st.clip_ok[k, c]:
            s_next = min(s_next, float(upper[k + 1]))
        stage = fuel_cost[k, c] + float(_state_cost(soc_final, soc[k], soc0))
        if m_prev >= 0 and st.mode[c] != m_prev:
            stage += switch[m_prev][st.mode[c]] - _TIE_COST
            if shift_penalty:
                stage += pen_scale * float(_shift_penalty(st.w_e[k, c], st.w_g[k, c], ref_e[k, m_prev],
                                                          ref_g[k, m_prev], I_e, I_g))
        objective += stage
        chosen_mode[k] = st.mode[c]
        chosen_col[k] = st.col[c]
        soc[k + 1] = s_next
        m_prev = int(st.mode[c])
    if soc_final == "free":
        objective += equivalent_fuel_g(soc0, soc[n], battery)
    elif soc_final == "thesis":
        objective += float(_state_cost("thesis", soc[n], soc0))
    return {"soc": soc, "mode": chosen_mode, "col": chosen_col, "objective": objective, "V": V[:, :n_rows],
            "grids": grids, "top": top, "t_back": t_back, "t_fwd": time.perf_counter() - t1}


def _build_frame(cs: CandidateSet, modes, chosen_mode, chosen_col, soc) -> pd.DataFrame:
    d = cs.demand
    n = d.n_steps
    cols = {name: np.full(n, np.nan) for name in CANDIDATE_FIELDS}
    for k in range(n):
        mc = cs.modes[chosen_mode[k]]
        c = chosen_col[k]
        if c < 0:
            continue
        for name in CANDIDATE_FIELDS:
            cols[name][k] = mc.data[name][k, c]
    info = cs.info
    t_dem = d.output_torque_demand_nm
    t_out = cols["output_torque_nm"]
    feasible = info.feasible.copy()
    t_out = np.where(feasible, t_out, 0.0)
    brake = np.where(info.braking, np.maximum(t_out - t_dem, 0.0), 0.0)
    shortfall = np.where(info.braking, 0.0, np.maximum(t_dem - t_out, 0.0))
    shortfall[shortfall < 1e-6] = 0.0
    frame = pd.DataFrame(
        {
            "time_s": d.time_s,
            "speed_m_s": d.speed_m_s,
            "acceleration_m_s2": d.acceleration_m_s2,
            "output_speed_rad_s": d.output_speed_rad_s,
            "output_torque_demand_nm": t_dem,
            "output_torque_nm": t_out,
            "brake_torque_nm": brake,
            "shortfall_nm": shortfall,
            "clutch_state": [modes[m].clutch_state for m in chosen_mode],
            "mode_type": pd.array([modes[m].mode_type for m in chosen_mode], dtype="Int64"),
            "mode_name": [modes[m].mode_name for m in chosen_mode],
            "engine_on": np.array([modes[m].engine_on for m in chosen_mode], dtype=bool) & feasible,
            "engine_speed_rad_s": cols["engine_speed_rad_s"],
            "engine_torque_nm": cols["engine_torque_nm"],
            "mg1_speed_rad_s": cols["mg1_speed_rad_s"],
            "mg1_torque_nm": cols["mg1_torque_nm"],
            "mg2_speed_rad_s": cols["mg2_speed_rad_s"],
            "mg2_torque_nm": cols["mg2_torque_nm"],
            "mg1_power_w": cols["mg1_power_w"],
            "mg2_power_w": cols["mg2_power_w"],
            "battery_power_w": cols["battery_power_w"],
            "soc": soc[:-1],
            "soc_end": soc[1:],
            "fuel_rate_g_s": cols["fuel_rate_g_s"],
            "wheel_power_w": d.wheel_power_w,
            "feasible": feasible,
            "operating_mode": chosen_mode,
        }
    )
    return frame


def _totals(frame, topology, cycle, powertrain, cs, soc, soc_final, grid, objective, shift_penalty,
            shift_cost_g, reduce) -> dict:
    d = cs.demand
    dt = d.dt_s
    battery = powertrain.battery
    engine_fuel = float(np.nansum(frame["fuel_rate_g_s"].to_numpy()) * dt)
    eq = equivalent_fuel_g(soc[0], soc[-1], battery)
    total = engine_fuel + eq
    distance_km = float(np.sum(d.speed_m_s) * dt / 1000.0)
    op = frame["operating_mode"].to_numpy()
    shifts = int(np.sum(op[1:] != op[:-1]))
    clutch = frame["clutch_state"].to_numpy()
    clutch_shifts = int(np.sum(clutch[1:] != clutch[:-1]))
    eng = frame["engine_on"].to_numpy()
    starts = int(np.sum(eng[1:] & ~eng[:-1]))
    per_type: dict[str, float] = {}
    for t, g in frame.groupby(frame["mode_type"].astype("string").fillna("none")):
        per_type[str(t)] = float(len(g) * dt)
    per_type = dict(sorted(per_type.items(), key=lambda kv: (len(kv[0]), kv[0])))
    per_state = {str(s): float(len(g) * dt) for s, g in frame.groupby("clutch_state")}
    short = frame["shortfall_nm"].to_numpy()
    info = cs.info
    bad = np.flatnonzero((short > 0) | ~frame["feasible"].to_numpy())
    infeasible = [
        {
            "time_s": float(d.time_s[k]),
            "shortfall_nm": float(short[k]),
            "demand_nm": float(d.output_torque_demand_nm[k]),
            "delivered_nm": float(frame["output_torque_nm"].iat[k]),
            "reason": info.reason[k] or "",
        }
        for k in bad
    ]
    wheel_pos = float(np.sum(np.maximum(d.wheel_power_w, 0.0)) * dt / 1000.0)
    missed = float(np.sum(short * d.output_speed_rad_s) * dt / 1000.0 * powertrain.vehicle.final_drive_efficiency)
    litres = total / FUEL_DENSITY_G_L
    return {
        "topology": topology.name,
        "cycle": cycle.name,
        "soc_final_mode": soc_final,
        "grid": grid.name,
        "engine_fuel_g": engine_fuel,
        "equivalent_fuel_g": eq,
        "total_fuel_g": total,
        "fuel_l_100km": litres / distance_km * 100.0 if distance_km > 0 else float("nan"),
        "distance_km": distance_km,
        "soc_initial": float(soc[0]),
        "soc_final": float(soc[-1]),
        "objective": float(objective),
        "mode_shifts": shifts,
        "clutch_shifts": clutch_shifts,
        "engine_starts": starts,
        "time_per_mode_type_s": per_type,
        "time_per_clutch_state_s": per_state,
        "infeasible_steps": len(infeasible),
        "shortfall_steps": int(np.sum(short > 0)),
        "max_shortfall_nm": float(short.max()) if short.size else 0.0,
        "missed_wheel_energy_kj": missed,
        "wheel_energy_kj": wheel_pos,
        "infeasible": infeasible,
        "n_operating_modes": len(cs.modes),
        "candidates_raw": cs.total_raw(),
        "candidates_kept": cs.total_kept(),
        "pareto_reduced": bool(cs.reduced),
        "shift_penalty": bool(shift_penalty),
        "shift_cost_g": float(shift_cost_g),
        "runtime_s": 0.0,
    }


# ------------------------------------------------------------------ baseline
def rule_based(
    candidates: CandidateSet,
    powertrain,
    soc_low: float | None = None,
    soc_high: float | None = None,
    charge_weight: float = 2.0,
) -> dict:
    """A simple thermostat strategy on the same candidate sets (a baseline for the DP).

    The engine switches on when the SoC falls below ``soc_low`` (default
    SoC_0 - 0.01) or when no engine-off candidate exists, and off again above
    ``soc_high`` (default SoC_0 + 0.005).  Engine off: the engine-off
    candidate drawing the least battery power.  Engine on: the engine-on
    candidate minimising ``fuel + charge_weight · λ · P_batt`` (λ the
    thesis's equivalence factor), which charges the battery.

    Returns
    -------
    dict
        ``engine_fuel_g``, ``soc_final``, ``soc`` (array, n+1), ``mode``
        (array of operating-mode indices), ``shifts``.
    """
    battery = powertrain.battery
    soc0 = float(powertrain.initial_soc)
    soc_low = soc0 - 0.01 if soc_low is None else soc_low
    soc_high = soc0 + 0.005 if soc_high is None else soc_high
    lam = charge_weight * equivalence_g_per_j(battery, soc0)
    dt = candidates.demand.dt_s
    n = candidates.n_steps
    soc = np.empty(n + 1)
    soc[0] = soc0
    modes = np.empty(n, dtype=int)
    fuel_total = 0.0
    on = False
    for k in range(n):
        if soc[k] < soc_low:
            on = True
        elif soc[k] > soc_high:
            on = False
        best = None
        for want_on in ([True] if on else [False, True]):
            options = []
            for mc in candidates.modes:
                if mc.mode.engine_on != want_on:
                    continue
                c = int(mc.count[k])
                f = mc.data["fuel_rate_g_s"][k, :c]
                p = mc.data["battery_power_w"][k, :c]
                ok = np.isfinite(f)
                nxt = soc[k] + battery.soc_change(soc[k], p, dt)
                ok &= (nxt >= battery.soc_min) & (nxt <= battery.soc_max + _SOC_TOL)
                if not ok.any():
                    continue
                score = np.where(ok, (f + lam * p) if want_on else p, np.inf)
                j = int(np.argmin(score))
                options.append((score[j], mc.mode.index, f[j], float(nxt[j])))
            if options:
                best = min(options)
                break
        if best is None:
            raise InfeasibleCycleError(f"rule-based strategy: no admissible control at step {k}")
        _, modes[k], f, soc[k + 1] = best
        soc[k + 1] = min(soc[k + 1], battery.soc_max)
        fuel_total += f * dt
    return {"engine_fuel_g": fuel_total, "soc_final": float(soc[-1]), "soc": soc, "mode": modes,
            "shifts": int(np.sum(modes[1:] != modes[:-1]))}
