"""Per-step candidate controls of every operating mode, and their Pareto reduction.

For each time step of a drive cycle and each *operating mode* (a useful
clutch state driven with the engine fuelled, or the same state with the
engine unfuelled), this module grids the mode's free controls (free speeds,
then free torques, from :class:`~hevpg_modes.gears.classify.ControlRelations`),
computes every component speed and torque from the mode's linear relations,
drops whatever violates a limit, and evaluates fuel rate and battery power.

Because the battery state of charge evolves with the battery power only, the
DP needs, for each (step, operating mode), nothing but the set of achievable
``(fuel rate, battery power)`` pairs; points dominated in both are never
optimal when the cost-to-go does not increase with SoC (see ``docs/dp.md``),
so each set is reduced to its Pareto front before the DP.

Conventions (``docs/dp.md``)
----------------------------
* Step ``k`` runs from sample ``k`` to ``k+1``: the vehicle is taken at the
  step's mean speed with the step's acceleration
  (:attr:`~hevpg_modes.cycles.drive_cycle.DriveCycle.step_mean_speed_m_s`,
  :attr:`~hevpg_modes.cycles.drive_cycle.DriveCycle.step_acceleration_m_s2`), so the
  kinetic-energy term of the demand telescopes exactly over the cycle.
* Quasi-static and lossless gearing: ``Σ T_a ω_a = T_out ω_out``.  The
  inertia torques of the engine and the MGs are neglected (their speeds
  between steps are not part of the DP state); the optional shift penalty of
  the thesis stands for the energy of the speed jumps.
* Traction (demand >= 0): the gearbox delivers the demand, or, when no mode
  can, the largest output torque any mode can deliver on the grid (the
  *shortfall* is reported, see :class:`StepInfo`).
* Braking (demand < 0): the gearbox output torque is a control between the
  largest regenerative torque the mode can take (an exact small LP over the
  actuator limits) and zero; the friction brakes take the rest.

References
----------
.. [1] D. Rajput, PhD thesis, Coventry University, 2023, sec. 3.2 (EMS).
.. [2] O. Sundström, L. Guzzella, "A generic dynamic programming Matlab
   function", IEEE CCA 2009 (grids, boundary line).
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from hevpg_modes.components.params import Powertrain
from hevpg_modes.constants import ENG, MG1
from hevpg_modes.energy.control_grid import GRIDS, ControlGrid, resolve_grid
from hevpg_modes.energy.mode_evaluation import CANDIDATE_FIELDS, evaluate_mode, mode_speed_grid, output_torque_range, pareto_mask
from hevpg_modes.energy.operating_modes import OperatingMode, StepDemand, operating_modes, step_demand
from hevpg_modes.errors import GridError

__all__ = [
    "ControlGrid",
    "GRIDS",
    "resolve_grid",
    "GridError",
    "OperatingMode",
    "operating_modes",
    "StepDemand",
    "step_demand",
    "StepInfo",
    "ModeCandidates",
    "CandidateSet",
    "generate_candidates",
    "evaluate_mode",
    "output_torque_range",
    "pareto_mask",
    "iter_mode_chunks",
    "mode_chunk_rows",
    "points_per_row",
    "CANDIDATE_FIELDS",
]


# ------------------------------------------------------------ candidate set
@dataclass(frozen=True)
class StepInfo:
    """Per-step facts the candidate generation established.

    Attributes
    ----------
    braking : array of bool
        Demand < 0 (friction brakes available).
    delivered_target_nm : array [N m]
        Output torque the candidates deliver in traction (the demand, or the
        capability where the demand exceeds it); the demand in braking.
    capability_nm : array [N m]
        Largest output torque of any mode on the grid (battery limits aside),
        computed where no mode meets the demand (NaN elsewhere).
    shortfall_nm : array [N m]
        ``demand - delivered`` in traction (>= 0).
    feasible : array of bool
        Some candidate exists (False: nothing can be done at that step).
    reason : list of str
        Why a step falls short or is infeasible ("" otherwise).
    """

    braking: np.ndarray
    delivered_target_nm: np.ndarray
    capability_nm: np.ndarray
    shortfall_nm: np.ndarray
    feasible: np.ndarray
    reason: list


@dataclass(frozen=True)
class ModeCandidates:
    """Candidates of one operating mode at every step, padded to a common width.

    Attributes
    ----------
    mode : OperatingMode
    data : dict of str -> array (n_steps, width)
        :data:`CANDIDATE_FIELDS`; padding has ``fuel_rate_g_s = inf``.
    count : array of int (n_steps,)
        Number of real candidates per step.
    n_raw : array of int (n_steps,)
        Feasible grid points before the Pareto reduction.
    reference_speed : dict of str -> array (n_steps,)
        Engine and MG1 speeds fixed by the kinematics at each step (NaN when
        free), used by the shift penalty.
    """

    mode: OperatingMode
    data: dict
    count: np.ndarray
    n_raw: np.ndarray
    reference_speed: dict

    @property
    def width(self) -> int:
        return self.data["fuel_rate_g_s"].shape[1]


@dataclass(frozen=True)
class CandidateSet:
    """Per-step candidates of every operating mode of a topology on a cycle.

    Attributes
    ----------
    modes : list of ModeCandidates
    demand : StepDemand
    info : StepInfo
    grid : ControlGrid
    reduced : bool
        True when each (step, mode) set is its Pareto front.
    both_fronts : bool
    runtime_s : float
    """

    modes: list
    demand: StepDemand
    info: StepInfo
    grid: ControlGrid
    reduced: bool
    both_fronts: bool
    runtime_s: float = 0.0

    @property
    def n_steps(self) -> int:
        return self.demand.n_steps

    def total_raw(self) -> int:
        """Feasible grid points over all steps and modes (before reduction)."""
        return int(sum(m.n_raw.sum() for m in self.modes))

    def total_kept(self) -> int:
        return int(sum(m.count.sum() for m in self.modes))

    def step_table(self, k: int) -> pd.DataFrame:
        """All candidates of step ``k`` as a DataFrame (one row per candidate).

        Parameters
        ----------
        k : int
            Step index of the drive cycle.

        Returns
        -------
        pandas.DataFrame
            Columns :data:`CANDIDATE_FIELDS` plus ``clutch_state``, ``engine_on``, ``mode_type``.
        """

        frames = []
        for mc in self.modes:
            n = int(mc.count[k])
            if n == 0:
                continue
            d = {name: mc.data[name][k, :n] for name in CANDIDATE_FIELDS}
            d["clutch_state"] = mc.mode.clutch_state
            d["engine_on"] = mc.mode.engine_on
            d["mode_type"] = mc.mode.mode_type
            frames.append(pd.DataFrame(d))
        return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=CANDIDATE_FIELDS)


def _compact(values: dict, keep: np.ndarray, n_rows: int):
    """Gather kept points of each row to the front, padded to the max count."""
    count = keep.sum(axis=1)
    width = max(int(count.max()) if count.size else 0, 1)
    # Kept points first, sorted by battery power (most charging first).
    key = np.where(keep, values["battery_power_w"], np.inf)
    order = np.argsort(key, axis=1, kind="stable")[:, :width]
    out = {}
    for name in CANDIDATE_FIELDS:
        arr = np.take_along_axis(values[name], order, axis=1)
        out[name] = arr
    pad = np.arange(width)[None, :] >= count[:, None]
    out["fuel_rate_g_s"] = np.where(pad, np.inf, out["fuel_rate_g_s"])
    out["battery_power_w"] = np.where(pad, np.inf, out["battery_power_w"])
    return out, count


def _reference_speeds(mode: OperatingMode, w_out: np.ndarray) -> dict:
    """Engine and MG1 speeds the mode fixes at each step (for the shift penalty).

    A speed set by the kinematics alone is that value; an idle machine whose
    speed the kinematics leave open is taken at rest (an unfuelled engine
    stops, an idle MG is spun down); a speed that is a free control of the
    mode is NaN (matched to whatever the next mode needs).
    """
    S = mode.relations.speed_matrix
    ref = {}
    for name, i in (("engine", ENG), ("mg1", MG1)):
        row = S[i]
        if np.all(np.isfinite(row)) and np.all(row[1:] == 0.0):
            ref[name] = row[0] * w_out
        elif not np.all(np.isfinite(row)):
            ref[name] = np.zeros(w_out.shape)
        else:
            ref[name] = np.full(w_out.shape, np.nan)
    return ref


def _capability(modes, powertrain, w_out, grid):
    """Largest output torque over every mode and free-speed grid point, and who gives it."""
    best = np.full(w_out.shape, -np.inf)
    best_mode = np.full(w_out.shape, -1)
    for mode in modes:
        speeds, ok = mode_speed_grid(mode, powertrain, w_out, grid.n_speed)
        _, t_max = output_torque_range(mode, powertrain, speeds)
        t_max = np.where(ok & np.isfinite(t_max), t_max, -np.inf).max(axis=1)
        better = t_max > best
        best = np.where(better, t_max, best)
        best_mode = np.where(better, mode.index, best_mode)
    return best, best_mode


def _limit_reason(mode: OperatingMode, powertrain, w_out: float, t: float, grid) -> str:
    """Name the actuator limits that bind when ``mode`` delivers ``t`` at ``w_out``."""
    res = evaluate_mode(mode, powertrain, np.array([w_out]), np.array([t]), grid)
    feas = res["feasible"][0]
    if not feas.any():
        return f"{mode.label}"
    j = int(np.argmin(np.where(feas, res["fuel_rate_g_s"][0], np.inf)))
    names = []
    for comp, motor in (("engine", powertrain.engine), ("mg1", powertrain.mg1), ("mg2", powertrain.mg2)):
        if comp == "engine" and not mode.engine_on:
            continue
        w = res[f"{comp}_speed_rad_s"][0, j]
        tq = res[f"{comp}_torque_nm"][0, j]
        if not np.isfinite(w):
            continue
        limit = float(motor.max_torque_nm(w))
        if abs(tq) >= limit - 1e-3 * max(limit, 1.0) and limit > 0:
            if comp == "engine":
                names.append("engine at full load")
            elif hasattr(motor, "max_torque_nm_abs") and limit < motor.max_torque_nm_abs - 1e-6:
                names.append(f"{comp} at its power limit")
            else:
                names.append(f"{comp} at its torque limit")
    what = ", ".join(names) if names else "actuator limits"
    return f"best mode {mode.label} [{mode.mode_name}]: {what}"


def _cap_to_capability(unmet, modes, powertrain, demand, grid, chunk_points, target, per_mode, capability,
                       reasons, feasible_step, short) -> None:
    """Steps ``unmet`` that no mode meets: cap the target at the capability and say why (arrays updated in place)."""
    w_out = demand.output_speed_rad_s
    t_dem = demand.output_torque_demand_nm
    braking = t_dem < 0.0
    cap, cap_mode = _capability(modes, powertrain, w_out[unmet], grid)
    capability[unmet] = cap
    ok = np.isfinite(cap) & (braking[unmet] | (cap >= -1e-9))
    for idx in np.flatnonzero(~ok):
        reasons[unmet[idx]] = "no operating mode is admissible at this speed (speed limits)"
    feasible_step[unmet[~ok]] = False
    over = ok & ~braking[unmet] & (t_dem[unmet] > cap + 1e-9)
    rows = unmet[over]
    if rows.size:
        # Deliver a hair inside the capability so that the LP optimum stays on the grid.
        target[rows] = np.maximum(cap[over] - 1e-9 * (1.0 + np.abs(cap[over])), 0.0)
        short[rows] = True
        for idx, k in zip(np.flatnonzero(over), rows):
            reasons[k] = (
                f"demand {t_dem[k]:.1f} N m exceeds the capability {cap[idx]:.1f} N m; "
                + _limit_reason(modes[cap_mode[idx]], powertrain, w_out[k], target[k], grid)
            )
        for mi, mode in enumerate(modes):
            sub = _evaluate_all_steps(mode, powertrain, w_out[rows], target[rows], braking[rows], grid,
                                      chunk_points)
            per_mode[mi] = _replace_rows(per_mode[mi], rows, sub)


def _bisect_battery_limited(redo, modes, powertrain, demand, grid, chunk_points, target, per_mode, reasons,
                            short) -> None:
    """Steps ``redo`` infeasible at the target (battery limits): bisect the deliverable torque (in place)."""
    w_out = demand.output_speed_rad_s
    t_dem = demand.output_torque_demand_nm
    braking = t_dem < 0.0
    lo_t = np.zeros(redo.size)
    hi_t = target[redo].copy()
    for _ in range(40):
        mid = 0.5 * (lo_t + hi_t)
        found = np.zeros(redo.size, dtype=bool)
        for mode in modes:
            res = evaluate_mode(mode, powertrain, w_out[redo], mid, grid)
            found |= res["feasible"].any(axis=1)
        lo_t = np.where(found, mid, lo_t)
        hi_t = np.where(found, hi_t, mid)
    target[redo] = lo_t
    short[redo] = True
    for idx, k in enumerate(redo):
        reasons[k] = (
            f"demand {t_dem[k]:.1f} N m needs more battery power than the battery limits allow "
            f"(max {powertrain.battery.max_discharge_power_w / 1e3:.0f} kW); delivered {lo_t[idx]:.1f} N m"
        )
    for mi, mode in enumerate(modes):
        sub = _evaluate_all_steps(mode, powertrain, w_out[redo], target[redo], braking[redo], grid, chunk_points)
        per_mode[mi] = _replace_rows(per_mode[mi], redo, sub)


def _mode_sets(modes, per_mode, still, reduce, both_fronts, w_out, idle_power_w=0.0) -> list[ModeCandidates]:
    """Each mode's candidates, Pareto-reduced (or every feasible point) and compacted.

    ``idle_power_w`` [W] is the battery power of a "do nothing" candidate (the accessory load).
    """
    n = w_out.size
    mode_sets = []
    for mode, blocks in zip(modes, per_mode):
        fuel = blocks["fuel_rate_g_s"]
        n_raw = np.isfinite(fuel).sum(axis=1)
        if reduce:
            keep = pareto_mask(fuel, blocks["battery_power_w"], both=both_fronts)
        else:
            keep = np.isfinite(fuel)
        data, count = _compact(blocks, keep, n)
        # Steps with no admissible control anywhere: one "do nothing" candidate
        # per mode (reported as infeasible, never silently skipped).
        for k in still:
            for name in CANDIDATE_FIELDS:
                data[name][k, :] = np.inf if name in ("fuel_rate_g_s", "battery_power_w") else np.nan
            data["fuel_rate_g_s"][k, 0] = 0.0
            data["battery_power_w"][k, 0] = idle_power_w
            data["output_torque_nm"][k, 0] = 0.0
            count[k] = 1
        mode_sets.append(
            ModeCandidates(mode, data, count, n_raw, _reference_speeds(mode, w_out))
        )
    return mode_sets


def generate_candidates(
    modes: Sequence[OperatingMode],
    powertrain: Powertrain,
    demand: StepDemand,
    grid: ControlGrid,
    reduce: bool = True,
    both_fronts: bool = False,
    chunk_points: int = 2_000_000,
) -> CandidateSet:
    """Evaluate every operating mode at every step; optionally keep the Pareto fronts.

    Parameters
    ----------
    modes : sequence of OperatingMode
    powertrain : Powertrain
    demand : StepDemand
    grid : ControlGrid
    reduce : bool
        Keep only the Pareto front of (fuel rate, battery power) per (step,
        mode).  ``False`` keeps every feasible grid point (the straightforward
        DP; for checks and benchmarks).
    both_fronts : bool
        See :func:`pareto_mask`.
    chunk_points : int
        Rows are processed in chunks of about this many grid points, which
        bounds memory.

    Returns
    -------
    CandidateSet
    """

    start = time.perf_counter()
    n = demand.n_steps
    w_out = demand.output_speed_rad_s
    t_dem = demand.output_torque_demand_nm
    braking = t_dem < 0.0
    # ---- first try the demand itself
    target = t_dem.copy()
    per_mode = [_evaluate_all_steps(mode, powertrain, w_out, target, braking, grid, chunk_points) for mode in modes]

    def any_feasible_now():
        found = np.zeros(n, dtype=bool)
        for blocks in per_mode:
            found |= np.isfinite(blocks["fuel_rate_g_s"]).any(axis=1)
        return found

    # ---- where no mode meets the demand: the capability (exact LP over the actuator
    # torque limits, maximised over the free-speed grid) and who gives it
    capability = np.full(n, np.nan)
    reasons = [""] * n
    feasible_step = np.ones(n, dtype=bool)
    short = np.zeros(n, dtype=bool)
    unmet = np.flatnonzero(~any_feasible_now())
    if unmet.size:
        _cap_to_capability(unmet, modes, powertrain, demand, grid, chunk_points, target, per_mode, capability,
                           reasons, feasible_step, short)
    target = np.where(feasible_step, target, 0.0)

    # ---- steps where nothing is feasible at the target (battery limits): bisect
    any_feasible = any_feasible_now()
    redo = np.flatnonzero(~any_feasible & feasible_step & ~braking & (target > 0))
    if redo.size:
        _bisect_battery_limited(redo, modes, powertrain, demand, grid, chunk_points, target, per_mode, reasons,
                                short)
        any_feasible = any_feasible_now()
    still = np.flatnonzero(~any_feasible)
    for k in still:
        if not reasons[k]:
            reasons[k] = "no admissible control in any operating mode (battery or actuator limits)"
        feasible_step[k] = False
    shortfall = np.where(~braking, np.maximum(t_dem - target, 0.0), 0.0)
    shortfall = np.where(feasible_step, shortfall, np.maximum(t_dem, 0.0))
    shortfall[shortfall < 1e-6] = 0.0

    accessories = powertrain.vehicle.accessory_load_w
    idle = float(powertrain.battery.soc_power_w(accessories)) if accessories else 0.0
    mode_sets = _mode_sets(modes, per_mode, still, reduce, both_fronts, w_out, idle)
    info = StepInfo(
        braking=braking,
        delivered_target_nm=np.where(braking, t_dem, target),
        capability_nm=capability,
        shortfall_nm=shortfall,
        feasible=feasible_step,
        reason=reasons,
    )
    return CandidateSet(mode_sets, demand, info, grid, reduce, both_fronts, time.perf_counter() - start)


def _replace_rows(blocks: dict, rows: np.ndarray, sub: dict) -> dict:
    width = max(blocks["fuel_rate_g_s"].shape[1], sub["fuel_rate_g_s"].shape[1])
    out = {}
    for name, arr in blocks.items():
        fill = np.inf if name in ("fuel_rate_g_s", "battery_power_w") else np.nan
        new = np.full((arr.shape[0], width), fill)
        new[:, : arr.shape[1]] = arr
        s = sub[name]
        new[rows] = fill
        new[rows, : s.shape[1]] = s
        out[name] = new
    return out


def _evaluate_all_steps(mode, powertrain, w_out, target, braking, grid, chunk_points) -> dict:
    """Evaluate one mode at every step; braking steps merge their torque levels.

    Returns a dict of arrays (n_steps, width) with infeasible points at
    ``fuel = inf``.
    """
    n = w_out.size
    pieces = list(iter_mode_chunks(mode, powertrain, w_out, target, braking, grid, chunk_points))
    width = max(p[1]["fuel_rate_g_s"].shape[1] for p in pieces)
    out = {}
    for name in CANDIDATE_FIELDS:
        fill = np.inf if name in ("fuel_rate_g_s", "battery_power_w") else np.nan
        arr = np.full((n, width), fill)
        for ks, res in pieces:
            arr[ks, : res[name].shape[1]] = res[name]
        out[name] = arr
    return out


def iter_mode_chunks(mode: OperatingMode, powertrain: Powertrain, w_out: np.ndarray, target: np.ndarray,
                     braking: np.ndarray, grid: ControlGrid,
                     chunk_points: int) -> Iterator[tuple[np.ndarray, dict[str, np.ndarray]]]:
    """Evaluate one mode at every step, a chunk of steps at a time (traction steps, then braking steps).

    Parameters
    ----------
    mode : OperatingMode
    powertrain : Powertrain
    w_out : ndarray [rad/s]
        Output speed of every step.
    target : ndarray [N m]
        Output torque to deliver at every step.
    braking : ndarray of bool
        Steps that brake (their friction-brake levels are tried too).
    grid : ControlGrid
    chunk_points : int
        Grid points per call of :func:`evaluate_mode` (bounds memory).

    Yields
    ------
    ks : ndarray of int
        The chunk's step indices.
    res : dict of ndarray
        :func:`evaluate_mode`'s fields, one row per step of ``ks`` (a braking
        step's brake levels merged into its row).
    """
    for ks, rows, brake_frac in mode_chunk_rows(mode, braking, grid, chunk_points):
        res = evaluate_mode(mode, powertrain, w_out[rows], target[rows], grid, brake_frac=brake_frac)
        if brake_frac is None:
            yield ks, res
        else:
            yield ks, {name: a.reshape(ks.size, -1) for name, a in res.items()}


def mode_chunk_rows(mode: OperatingMode, braking: np.ndarray, grid: ControlGrid,
                    chunk_points: int) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray | None]]:
    """The chunks in which one mode is evaluated over a cycle: traction steps, then braking steps.

    The one chunking of the DP's candidates (:func:`iter_mode_chunks`) and of
    the screening's mode summaries, which must see the same grid points.

    Parameters
    ----------
    mode : OperatingMode
    braking : ndarray of bool
        Steps that brake (each is evaluated once per friction-brake level).
    grid : ControlGrid
    chunk_points : int
        Grid points per chunk (bounds memory).

    Yields
    ------
    ks : ndarray of int
        The chunk's step indices.
    rows : ndarray of int
        The step of each evaluated row: ``ks``, or each braking step once per brake level.
    brake_frac : ndarray or None
        Each row's fraction of the admissible regeneration (None: traction rows).
    """
    levels_brake = grid.n_brake_engine if mode.engine_on else grid.n_brake
    fracs = np.linspace(1.0, 0.0, max(levels_brake, 1))
    per_row = points_per_row(mode, grid)
    for idx, is_brake in ((np.flatnonzero(~braking), False), (np.flatnonzero(braking), True)):
        levels = fracs.size if is_brake else 1
        rows_per_chunk = max(1, chunk_points // max(per_row * levels, 1))
        for start in range(0, idx.size, rows_per_chunk):
            ks = idx[start:start + rows_per_chunk]
            if is_brake:
                yield ks, np.repeat(ks, levels), np.tile(fracs, ks.size)
            else:
                yield ks, ks, None


def points_per_row(mode: OperatingMode, grid: ControlGrid) -> int:
    """Control-grid points per step of one mode (free speeds × free torques).

    Parameters
    ----------
    mode : OperatingMode
    grid : ControlGrid

    Returns
    -------
    int
    """
    ns, m = mode.n_free_speeds, mode.n_free_torques
    n_s = 1 if ns == 0 else (grid.n_speed if ns == 1 else grid.n_speed ** 2)
    n_t = 1 if m == 0 else (grid.n_torque if m == 1 else grid.n_torque_2d ** 2)
    return n_s * n_t
