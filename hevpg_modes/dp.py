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
from typing import Any

import numpy as np
import pandas as pd

from .candidates import (
    CANDIDATE_FIELDS,
    CandidateSet,
    ControlGrid,
    GRIDS,
    OperatingMode,
    generate_candidates,
    operating_modes,
    resolve_grid,
    step_demand,
)
from .errors import HevpgError, InfeasibleCycleError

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
#: Engine efficiency of the thesis's equivalent-fuel term (eq. 3.72).
EQUIVALENT_ENGINE_EFFICIENCY = 0.35
#: ``η_char / η_dischar`` of the thesis's equivalent-fuel term (eq. 3.72).
CHARGE_DISCHARGE_FACTOR = 0.75
#: Heating value of the thesis's equivalent-fuel term [J/kg].
FUEL_LHV_J_KG = 42.0e6
#: Gasoline density for L/100 km [g/L] (EN 228 allows 720-775 kg/m^3).
FUEL_DENSITY_G_L = 745.0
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


class DPOptionError(HevpgError, ValueError):
    """An invalid option of :func:`run_dp`."""


# ------------------------------------------------------------------ accounting
def battery_energy_j(soc_from: float, soc_to: float, battery) -> float:
    """Stored energy released when the SoC falls from ``soc_from`` to ``soc_to`` [J].

    Energy-counting batteries: ``ΔSoC * capacity_j``.  Internal-resistance
    batteries: ``Q ∫ V_oc(s) ds`` (the open-circuit energy).
    """
    if hasattr(battery, "capacity_j"):
        return float((soc_from - soc_to) * battery.capacity_j)
    if hasattr(battery, "capacity_c") and hasattr(battery, "open_circuit_voltage"):
        s = np.linspace(soc_to, soc_from, 65)
        voc = battery.open_circuit_voltage(s)
        return float(battery.capacity_c * np.trapezoid(voc, s))
    raise DPOptionError(f"battery {type(battery).__name__} exposes neither capacity_j nor capacity_c")


def equivalent_fuel_g(soc_initial: float, soc_final: float, battery) -> float:
    """Fuel that stands for a net SoC change, the thesis's accounting [g].

    ``m_eq = E_drop · 0.75 / (0.35 · 42 MJ/kg)``: the fuel an engine at 35%
    efficiency would burn to put back the energy drawn from the battery, with
    the thesis's charge/discharge factor 0.75 (eq. 3.72; a 10-point drop of
    the 27 kWh pack gives 495.9 g, as in Table 3.3).  A net SoC *gain* is
    credited at the same rate (negative result), so the accounting is linear.

    Parameters
    ----------
    soc_initial, soc_final : float [-]
    battery : Battery
        Supplies the energy content (see :func:`battery_energy_j`).

    Returns
    -------
    float [g]
    """
    energy = battery_energy_j(soc_initial, soc_final, battery)
    return energy * CHARGE_DISCHARGE_FACTOR / (EQUIVALENT_ENGINE_EFFICIENCY * FUEL_LHV_J_KG) * 1e3


def _equivalence_g_per_j(battery, soc: float) -> float:
    """Marginal equivalent fuel of stored energy [g/J] (the free-SoC λ)."""
    return CHARGE_DISCHARGE_FACTOR / (EQUIVALENT_ENGINE_EFFICIENCY * FUEL_LHV_J_KG) * 1e3


# ------------------------------------------------------------------ caching
_MODE_CACHE: dict[str, list] = {}


def modes_for(topology) -> list[OperatingMode]:
    """Operating modes of a topology (classification cached per topology text)."""
    from .topology import Topology, load_topology

    if not isinstance(topology, Topology):
        topology = load_topology(topology)
    key = topology.to_yaml()
    if key not in _MODE_CACHE:
        _MODE_CACHE[key] = operating_modes(topology)
    return _MODE_CACHE[key]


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
        Cost-to-go on the SoC grid, shape (n_steps + 1, n_soc, n_modes).
    soc_grid : numpy.ndarray
    boundary_soc : numpy.ndarray
        Lower boundary line (lowest SoC from which the constraints can still
        be met), shape (n_steps + 1,).
    """

    frame: pd.DataFrame
    totals: dict
    candidates: CandidateSet = field(repr=False)
    modes: list = field(repr=False)
    value: np.ndarray = field(repr=False)
    soc_grid: np.ndarray = field(repr=False)
    boundary_soc: np.ndarray = field(repr=False)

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
@dataclass
class _Step:
    """Candidates of all modes at one step, flattened (mode-major)."""

    mode: np.ndarray  # (C,) operating-mode index
    starts: np.ndarray  # (M,) first column of each mode
    fuel: np.ndarray
    power: np.ndarray
    w_e: np.ndarray
    w_g: np.ndarray
    clip_ok: np.ndarray  # (C,) overflow above soc_max may be dissipated (braking, engine off)
    col: np.ndarray  # (C,) column in the mode's candidate array (-1: dummy)


def _flatten_steps(cs: CandidateSet) -> list[_Step]:
    n = cs.n_steps
    M = len(cs.modes)
    braking = cs.info.braking
    steps = []
    engine_on = np.array([mc.mode.engine_on for mc in cs.modes])
    for k in range(n):
        mode_idx, cols, starts = [], [], []
        pos = 0
        for mi, mc in enumerate(cs.modes):
            c = int(mc.count[k])
            starts.append(pos)
            if c == 0:
                mode_idx.append(np.array([mi]))
                cols.append(np.array([-1]))
                pos += 1
            else:
                mode_idx.append(np.full(c, mi))
                cols.append(np.arange(c))
                pos += c
        mode_arr = np.concatenate(mode_idx)
        col_arr = np.concatenate(cols)
        fuel = np.empty(mode_arr.size)
        power = np.empty(mode_arr.size)
        w_e = np.empty(mode_arr.size)
        w_g = np.empty(mode_arr.size)
        for mi, mc in enumerate(cs.modes):
            sel = mode_arr == mi
            c = col_arr[sel]
            if c[0] < 0:
                fuel[sel] = np.inf
                power[sel] = 0.0
                w_e[sel] = np.nan
                w_g[sel] = np.nan
                continue
            fuel[sel] = mc.data["fuel_rate_g_s"][k, c]
            power[sel] = mc.data["battery_power_w"][k, c]
            w_e[sel] = mc.data["engine_speed_rad_s"][k, c]
            w_g[sel] = mc.data["mg1_speed_rad_s"][k, c]
        clip_ok = np.full(mode_arr.size, bool(braking[k])) & ~engine_on[mode_arr]
        steps.append(_Step(mode_arr, np.array(starts), fuel, power, w_e, w_g, clip_ok, col_arr))
    return steps


#: Finite stand-in for an infinite cost-to-go (keeps the interpolation free of inf - inf).
BIG = 1e30
#: Costs above this are infeasible.
INFEASIBLE_COST = 1e20


class _Interp:
    """Linear interpolation of V on a uniform SoC grid plus a lower boundary point.

    ``V`` holds :data:`BIG` where infeasible (below the boundary line).  Between
    the boundary point ``b`` (value ``vb``) and the first grid point above it
    the interpolation runs from the boundary point, as in the boundary-line
    method; below ``b`` the cost is infinite.
    """

    def __init__(self, grid: np.ndarray):
        self.grid = grid
        self.lo = float(grid[0])
        self.hi = float(grid[-1])
        self.ds = float(grid[1] - grid[0])
        self.n = grid.size

    def __call__(self, V: np.ndarray, b: float, vb: np.ndarray, q: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Interpolate ``V[:, cols]`` at SoC values ``q`` (Q, C); returns (Q, C)."""
        M = V.shape[1]
        q = np.where((q < b) & (q >= b - _SOC_TOL), b, q)
        q = np.where(q > self.hi, np.where(q <= self.hi + _SOC_TOL, self.hi, np.nan), q)
        out = ~(q >= b)  # also NaN / -inf (infeasible transitions)
        x = (np.where(out, self.lo, q) - self.lo) / self.ds
        i = np.minimum(x.astype(np.int64), self.n - 2)
        w = x - i
        idx = i * M + cols[None, :]
        Vf = V.ravel()
        v0 = Vf[idx]
        v1 = Vf[idx + M]
        val = v0 + w * (v1 - v0)
        ib = int((b - self.lo) // self.ds)
        if ib < self.n - 1 and self.grid[ib] < b - 1e-15:
            special = (i == ib) & ~out
            if special.any():
                r, c = np.nonzero(special)
                s1 = self.grid[ib + 1]
                t = (q[r, c] - b) / (s1 - b)
                vbc = vb[cols[c]]
                val[r, c] = vbc + t * (v1[r, c] - vbc)
        val[out] = BIG
        return val


def _shift_penalty(w_e_new, w_g_new, ref_e, ref_g, inertia_e, inertia_g):
    """Thesis ``½ γ (I_e Δω_e² + I_mg1 Δω_mg1²)`` [J] for a change of mode.

    A speed left free by the old mode (NaN reference) is taken as matched to
    the new one (the free speed can be moved there before the shift); an
    unknown new speed (idle machine) books nothing.
    """
    de = np.nan_to_num(w_e_new - ref_e)
    dg = np.nan_to_num(w_g_new - ref_g)
    return 0.5 * SHIFT_GAMMA * (inertia_e * de * de + inertia_g * dg * dg)


def _boundary_line(steps, battery, dt, soc_low_end, soc_min, soc_max):
    """Lowest SoC at each step from which the lower constraints can still be met.

    ``b_N`` is the lower final-SoC bound; ``b_k`` solves
    ``b_k + ΔSoC(b_k, P_min,k) = b_{k+1}`` with ``P_min,k`` the most charging
    candidate of step ``k`` (fixed-point iteration; exact in one step for an
    energy-counting battery), and is at least ``soc_min``.
    """
    n = len(steps)
    b = np.empty(n + 1)
    b[n] = max(soc_low_end, soc_min)
    for k in range(n - 1, -1, -1):
        st = steps[k]
        finite = np.isfinite(st.fuel)
        p_min = float(np.min(st.power[finite])) if finite.any() else 0.0
        s = b[k + 1]
        for _ in range(6):
            s_new = b[k + 1] - float(battery.soc_change(s, p_min, dt))
            if not np.isfinite(s_new):
                break
            if abs(s_new - s) < 1e-15:
                s = s_new
                break
            s = s_new
        b[k] = max(s, soc_min)
    return b


def _stage_cost(objective, fuel, power, q, dt, soc0):
    """Stage cost for states ``q`` (Q,) and candidates (C,) -> (Q, C)."""
    if objective == "thesis":
        beta_m, _, beta_soc = THESIS_BETA
        eqv = np.maximum(power, 0.0) * CHARGE_DISCHARGE_FACTOR / (EQUIVALENT_ENGINE_EFFICIENCY * FUEL_LHV_J_KG) * 1e3
        c = beta_m * (fuel + eqv) * dt / THESIS_FUEL_SCALE
        return c[None, :] + beta_soc * (soc0 - q[:, None]) ** 2
    return np.broadcast_to((fuel * dt)[None, :], (q.size, fuel.size))


def _penalty_scale(objective) -> float:
    """Cost units per joule of the shift penalty ṡ."""
    if objective == "thesis":
        return THESIS_BETA[1]
    # Fuel objectives: ṡ counted as fuel at the equivalent engine efficiency [g/J].
    return 1e3 / (EQUIVALENT_ENGINE_EFFICIENCY * FUEL_LHV_J_KG)


def _next_soc(battery, q, power, dt, clip_ok, soc_max):
    from .components.battery import EnergyCountingBattery

    if type(battery) is EnergyCountingBattery:
        # SoC change independent of SoC: one value per candidate.
        s_next = q[:, None] + (-power * dt / battery.capacity_j)[None, :]
    else:
        s_next = q[:, None] + battery.soc_change(q[:, None], power[None, :], dt)
    s_next = np.where(clip_ok[None, :], np.minimum(s_next, soc_max), s_next)
    s_next = np.where(np.isnan(s_next), -np.inf, s_next)
    return np.where(s_next > soc_max + _SOC_TOL, -np.inf, s_next)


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
    from .components.params import load_powertrain
    from .cycles import DriveCycle, load_cycle
    from .topology import Topology, load_topology

    t_start = time.perf_counter()
    if soc_final not in SOC_FINAL_OPTIONS:
        raise DPOptionError(f"unknown soc_final {soc_final!r}; valid options: {', '.join(SOC_FINAL_OPTIONS)}")
    if not isinstance(topology, Topology):
        topology = load_topology(topology)
    if not isinstance(cycle, DriveCycle):
        cycle = load_cycle(cycle)
    if repeat != 1:
        cycle = cycle.repeat(repeat)
    if powertrain is None:
        powertrain = load_powertrain()
    grid = resolve_grid(grid)
    if shift_cost_g < 0 or not np.isfinite(shift_cost_g):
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
    t_cand = time.perf_counter()
    if candidates is None:
        demand = step_demand(cycle, powertrain)
        candidates = generate_candidates(modes, powertrain, demand, grid, reduce=reduce,
                                         both_fronts=(soc_final == "thesis"))
    else:
        if candidates.n_steps != cycle.n_steps:
            raise DPOptionError(
                f"candidates cover {candidates.n_steps} steps but the cycle has {cycle.n_steps}"
            )
    t_cand = time.perf_counter() - t_cand
    info = candidates.info
    if strict and (info.shortfall_nm > 0).any():
        k = int(np.flatnonzero(info.shortfall_nm > 0)[0])
        raise InfeasibleCycleError(
            f"{topology.name} cannot follow {cycle.name}: {(info.shortfall_nm > 0).sum()} step(s) fall short, "
            f"first at t = {candidates.demand.time_s[k]:g} s ({info.reason[k]})"
        )
    demand = candidates.demand
    dt = demand.dt_s
    steps = _flatten_steps(candidates)
    n = len(steps)
    M = len(modes)

    soc_grid = np.linspace(battery.soc_min, battery.soc_max, grid.n_soc)
    interp = _Interp(soc_grid)
    low_end = soc_target if soc_final == "sustain" else battery.soc_min
    b = _boundary_line(steps, battery, dt, low_end, battery.soc_min, battery.soc_max)
    if b[0] > soc0 + _SOC_TOL or np.any(b > battery.soc_max + _SOC_TOL):
        k = int(np.argmax(b > battery.soc_max + _SOC_TOL)) if np.any(b > battery.soc_max + _SOC_TOL) else 0
        raise InfeasibleCycleError(
            f"{topology.name} on {cycle.name}: the SoC constraints cannot be met; charging as hard as possible "
            f"from SoC_0 = {soc0:.3f} cannot reach the final bound {low_end:.3f} "
            f"(boundary line needs SoC {b[k]:.4f} at t = {demand.time_s[min(k, n - 1)]:g} s, above the start "
            f"or the window)"
        )

    # Terminal cost.
    V = np.empty((n + 1, grid.n_soc, M))
    Vb = np.empty((n + 1, M))
    if soc_final == "sustain":
        term = np.where(soc_grid >= soc_target - _SOC_TOL, 0.0, BIG)
        term_b = 0.0
    elif soc_final == "free":
        term = np.array([equivalent_fuel_g(soc0, s, battery) for s in soc_grid])
        term_b = equivalent_fuel_g(soc0, b[n], battery)
    else:
        term = THESIS_BETA[2] * (soc0 - soc_grid) ** 2
        term_b = THESIS_BETA[2] * (soc0 - b[n]) ** 2
    term = np.where(soc_grid >= b[n] - _SOC_TOL, term, BIG)
    V[n] = term[:, None]
    Vb[n] = term_b

    pen_scale = _penalty_scale(soc_final)
    I_e = float(powertrain.engine.inertia_kg_m2)
    I_g = float(powertrain.mg1.inertia_kg_m2)
    ref_e = np.stack([mc.reference_speed["engine"] for mc in candidates.modes], axis=1)  # (n, M)
    ref_g = np.stack([mc.reference_speed["mg1"] for mc in candidates.modes], axis=1)
    switch = (1.0 - np.eye(M)) * (shift_cost_g + _TIE_COST)  # [old, new]

    def bellman(k, q, Vn, bn, vbn):
        """Values (Q, M) of states q at step k for every current (old) mode."""
        st = steps[k]
        s_next = _next_soc(battery, q, st.power, dt, st.clip_ok, battery.soc_max)
        total = _stage_cost(soc_final, st.fuel, st.power, q, dt, soc0) + interp(Vn, bn, vbn, s_next, st.mode)
        best_new = np.minimum.reduceat(total, st.starts, axis=1)  # (Q, M) best per new mode
        if not shift_penalty:
            return np.min(best_new[:, None, :] + switch[None, :, :], axis=2)
        out = np.empty((q.size, M))
        groups: dict = {}
        for m_old in range(M):
            key = (ref_e[k, m_old], ref_g[k, m_old])
            key = tuple(np.nan_to_num(np.array(key), nan=np.inf))
            groups.setdefault(key, []).append(m_old)
        for key, olds in groups.items():
            pen = pen_scale * _shift_penalty(st.w_e, st.w_g, ref_e[k, olds[0]], ref_g[k, olds[0]], I_e, I_g)
            best_pen = np.minimum.reduceat(total + pen[None, :], st.starts, axis=1)
            for m_old in olds:
                cand = best_pen + switch[m_old][None, :]
                cand[:, m_old] = best_new[:, m_old]
                out[:, m_old] = cand.min(axis=1)
        return out

    for k in range(n - 1, -1, -1):
        q = np.append(soc_grid, b[k])
        vals = bellman(k, q, V[k + 1], b[k + 1], Vb[k + 1])
        vals = np.minimum(vals, BIG)
        vals[:-1][soc_grid < b[k] - _SOC_TOL] = BIG
        V[k] = vals[:-1]
        Vb[k] = vals[-1]
    t_dp = time.perf_counter()

    # ---- forward pass: re-optimise at the actual SoC
    soc = np.empty(n + 1)
    soc[0] = soc0
    chosen_mode = np.empty(n, dtype=int)
    chosen_col = np.empty(n, dtype=int)
    m_prev = -1
    objective = 0.0
    for k in range(n):
        st = steps[k]
        q = np.array([soc[k]])
        s_next = _next_soc(battery, q, st.power, dt, st.clip_ok, battery.soc_max)
        total = (_stage_cost(soc_final, st.fuel, st.power, q, dt, soc0)
                 + interp(V[k + 1], b[k + 1], Vb[k + 1], s_next, st.mode))[0]
        if m_prev >= 0:
            total = total + switch[m_prev][st.mode]
            if shift_penalty:
                pen = pen_scale * _shift_penalty(st.w_e, st.w_g, ref_e[k, m_prev], ref_g[k, m_prev], I_e, I_g)
                total = total + np.where(st.mode != m_prev, pen, 0.0)
        j = int(np.argmin(total))
        if not total[j] < INFEASIBLE_COST:
            raise InfeasibleCycleError(
                f"{topology.name} on {cycle.name}: no admissible control at t = {demand.time_s[k]:g} s "
                f"from SoC {soc[k]:.4f} (the SoC window [{battery.soc_min}, {battery.soc_max}] or the final-SoC "
                f"bound cannot be respected)"
            )
        objective += float(total[j] - interp(V[k + 1], b[k + 1], Vb[k + 1], s_next[:, [j]], st.mode[[j]])[0, 0])
        chosen_mode[k] = st.mode[j]
        chosen_col[k] = st.col[j]
        soc[k + 1] = float(s_next[0, j])
        m_prev = int(st.mode[j])
    t_fwd = time.perf_counter()
    if soc_final == "free":
        objective += equivalent_fuel_g(soc0, soc[n], battery)
    elif soc_final == "thesis":
        objective += THESIS_BETA[2] * (soc0 - soc[n]) ** 2

    frame = _build_frame(candidates, modes, chosen_mode, chosen_col, soc)
    totals = _totals(frame, topology, cycle, powertrain, candidates, soc, soc_final, grid, objective,
                     shift_penalty, shift_cost_g, reduce)
    runtime = time.perf_counter() - t_start
    totals["runtime_s"] = runtime
    totals["timing_s"] = {
        "candidates": float(candidates.runtime_s if t_cand > 1e-3 else 0.0),
        "backward": float(t_dp - t_start - t_cand),
        "forward": float(t_fwd - t_dp),
    }
    return DPResult(frame, totals, candidates, modes, V, soc_grid, b)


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
