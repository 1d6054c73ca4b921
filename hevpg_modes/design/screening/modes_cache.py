"""Operating modes of a column-space key, and their per-step candidates computed once per distinct mode.

A mode's candidates depend only on its control relations (component-level
speed and torque maps, which speeds and torques are free) and on the engine
being fuelled, never on the layout it came from, so they are computed once
per distinct :func:`relation_key` for every design of every layout.  They
are computed with the demand of the cycle as the target torque, exactly as
:func:`~hevpg_modes.energy.candidates.generate_candidates` does at every step where
some mode of the topology meets the demand; a design that meets the demand
at every step therefore has exactly these candidates.

The bound and the followability test need, per step, only whether some
candidate exists, the smallest Lagrangian value and the largest SoC gain.
Those are the same over every grid point as over the Pareto front the DP
keeps (a dominated point never beats the point dominating it), so
:func:`mode_summary` reduces :func:`~hevpg_modes.energy.mode_evaluation.evaluate_mode`'s
grid directly, chunk by chunk: no Pareto sort, no compaction, no full-width
candidate arrays; the values are bit-identical to those of the candidates.

The functions here are pure functions of picklable data (keys, modes,
cycles, grid name, powertrain), so they run on any executor.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from hevpg_modes.base.run_control import tune_worker_malloc
from hevpg_modes.components.params import Powertrain, load_powertrain
from hevpg_modes.constants import ENG, MG1, MG2
from hevpg_modes.energy.accounting import battery_energy_j, equivalence_g_per_j
from hevpg_modes.energy.candidates import iter_mode_chunks, mode_chunk_rows, points_per_row
from hevpg_modes.energy.control_grid import ControlGrid, resolve_grid
from hevpg_modes.energy.mode_evaluation import evaluate_mode_lean
from hevpg_modes.energy.operating_modes import OperatingMode, StepDemand, step_demand
from hevpg_modes.energy.transition_costs import mode_reference_speeds
from hevpg_modes.gears.classify import control_relations
from hevpg_modes.gears.mode_types import MODE_TYPE_NAMES
from hevpg_modes.gears.state_keys import classify_key

if TYPE_CHECKING:  # the type only
    from hevpg_modes.cycles.drive_cycle import DriveCycle

# Per key: ``(relation key, engine_on, mode_type)`` of each of its operating modes.
_KeyRelations = list[tuple[str, bool, int | None]]

__all__ = ["ModeSummary", "key_modes", "relation_key", "mode_summary", "distinct_demands", "stored_summary", "mode_cost", "key_relations", "summarise_modes",
           "summarise_keys", "mu_scales", "summary_inputs", "reference_mode_summary"]

#: Multipliers of the Lagrangian bound, as multiples of the equivalence rate (sustain: any >= 1 is valid).
_MU_SCALES = tuple(float(x) for x in np.geomspace(1.0, 4.0, 16))


def mu_scales(soc_final: str) -> tuple[float, ...]:
    """Multipliers (in units of the fuel-equivalence rate of SoC) the bound is evaluated at.

    Parameters
    ----------
    soc_final : {"sustain", "free"}

    Returns
    -------
    tuple of float
        ``(1.0,)`` for ``free`` (the objective itself separates), a
        geometric grid on [1, 4] for ``sustain``.
    """
    return (1.0,) if soc_final == "free" else _MU_SCALES


def relation_key(mode: OperatingMode) -> str:
    """Identity of a mode's candidates: engine fuelled, exact speed and torque maps, free controls.

    Parameters
    ----------
    mode : OperatingMode

    Returns
    -------
    str
    """
    r = mode.relations
    return repr((mode.engine_on, r.free_speeds, r.free_torques, r.active, r.locked,
                 tuple(map(str, r.speed_matrix_exact)), r.speed_matrix_exact.shape,
                 tuple(map(str, r.torque_matrix_exact)), r.torque_matrix_exact.shape))


@lru_cache(maxsize=100_000)
def key_modes(key: tuple, inertias: tuple, max_dof: int) -> tuple:
    """The operating modes of a useful state given by its column-space key.

    As :func:`~hevpg_modes.energy.operating_modes.operating_modes` builds them from
    ``classify_state``: the state with every active component in use
    (engine fuelled if it is active), then the engine-off mode when the
    engine is active.  Modes with more than two free speeds or torques are
    left out, as there.

    Parameters
    ----------
    key : tuple of int rows
        Column-space key (a basis of the component speed space, rows).
    inertias : tuple of Fraction
    max_dof : int

    Returns
    -------
    tuple of OperatingMode
        ``index`` 0 (re-numbered per design).
    """

    kc = classify_key(key, inertias, max_dof)
    K = sp.Matrix(key).T
    pairs = []
    main = control_relations(K, kc.active, kc.locked)
    if main is not None:
        pairs.append((bool(main.active[ENG]), kc.mode_type, main))
    if kc.active[ENG]:
        off = control_relations(K, kc.active, kc.locked, hold_engine=True)
        if off is not None:
            pairs.append((False, kc.engine_off_type, off))
    out = []
    for on, mtype, rel in pairs:
        if len(rel.free_speeds) > 2 or len(rel.free_torques) > 2:
            continue
        name = MODE_TYPE_NAMES.get(mtype, "unclassified") if mtype else "unclassified"
        out.append(OperatingMode(0, "", on, mtype, name, rel))
    return tuple(out)


@dataclass(frozen=True)
class ModeSummary:
    """What the bound and the followability test need of one mode on one cycle.

    Attributes
    ----------
    feasible : numpy.ndarray of bool, shape (n,)
        The mode meets the demand at the step.
    lagrangian : numpy.ndarray, shape (n_mu, n)
        ``min_c [fuel_c dt - μ ΔSoC_c]`` per multiplier and step [g] (inf: no candidate).
    max_charge : numpy.ndarray, shape (n,)
        Largest SoC gain of a candidate [-] (-inf: none).
    min_speed : numpy.ndarray, shape (3, n), optional
        Smallest speed a candidate gives the engine (``max(ω_e, 0)``), MG1
        and MG2 (``|ω|``) [rad/s] (an unknown speed counts as 0; 0 where the
        mode has no candidate): what the transition-cost bound needs of the
        speeds after a change (:func:`~hevpg_modes.design.screening.bound.transition_bounds`).
        None (summaries saved before it existed): taken as 0, still a bound.
    reference_ratio : numpy.ndarray, shape (3,), optional
        The mode's engine, MG1 and MG2 reference speeds per unit output
        speed [-] (:func:`~hevpg_modes.energy.transition_costs.mode_reference_speeds`
        at an output speed of 1; NaN: a free speed).  None: all free.
    """

    feasible: np.ndarray
    lagrangian: np.ndarray
    max_charge: np.ndarray
    min_speed: np.ndarray | None = None
    reference_ratio: np.ndarray | None = None


def _round_down(exact: np.ndarray, dtype) -> np.ndarray:
    """``exact`` in the narrower ``dtype``, every value rounded toward -inf (a lower bound stays one)."""
    low = exact.astype(dtype)
    over = low > exact
    if over.any():
        low[over] = np.nextafter(low[over], dtype(-np.inf))
    return low


def stored_summary(summary: ModeSummary) -> ModeSummary:
    """The summary as the screening keeps it: Lagrangian minima in float32, smallest speeds in float16, rounded down.

    Rounded down they are still lower bounds (the certificate holds), and a
    3-PG space's ~34 000 modes then take half the memory (docs/screening.md).
    A float16 speed is within 0.1 % of the exact one (below 65 504 rad/s).

    Parameters
    ----------
    summary : ModeSummary

    Returns
    -------
    ModeSummary
    """
    speed = summary.min_speed
    return replace(summary, lagrangian=_round_down(summary.lagrangian, np.float32),
                   min_speed=None if speed is None else _round_down(speed, np.float16))


def mode_cost(mode: OperatingMode, grid: ControlGrid) -> int:
    """Relative evaluation cost of a mode (grid points per step, traction plus braking levels).

    Parameters
    ----------
    mode : OperatingMode
    grid : ControlGrid

    Returns
    -------
    int
    """
    levels = grid.n_brake_engine if mode.engine_on else grid.n_brake
    return points_per_row(mode, grid) * (1 + max(levels, 1))


def _smallest_speeds(res: dict, finite: np.ndarray) -> list[np.ndarray]:
    """Per row of a chunk, the smallest engine, MG1, MG2 speed over the points ``finite``, as the bound orders them.

    The engine's ``max(ω, 0)``: its crank friction rises with it and its
    ``ω²`` is at least its square; the MGs' ``|ω|`` [rad/s].  An unknown
    (NaN) speed books no transition cost
    (:func:`~hevpg_modes.energy.transition_costs.rotor_gain_j`), so 0 orders
    it correctly.  inf on a row without a point.
    """
    out = []
    for name in ("engine_speed_rad_s", "mg1_speed_rad_s", "mg2_speed_rad_s"):
        w = np.nan_to_num(np.asarray(res[name], dtype=float), nan=0.0)  # often one value per row: cheap here
        w = np.maximum(w, 0.0) if name == "engine_speed_rad_s" else np.abs(w)
        out.append(np.min(np.broadcast_to(w, finite.shape), axis=1, where=finite, initial=np.inf))
    return out


def _reduce_points(summary, ks, pts, fuel, power, speeds, n_t, row_points, dt, capacity_j, mus) -> None:
    """Fold the feasible points of one chunk into ``summary`` = (feasible, lagrangian, max_charge, min_speed).

    ``pts`` are :func:`~hevpg_modes.energy.mode_evaluation.evaluate_mode_lean`'s
    flat point indices (increasing), ``row_points`` the points of one step
    (all its brake levels), so ``pts // row_points`` indexes ``ks``; the
    arithmetic is that of the full candidate grid, element by element, so
    the values are bit-identical to those of the candidates.
    """
    if pts.size == 0:
        return
    rows = pts // row_points
    cost = fuel * dt
    dsoc = -power * (dt / capacity_j)
    # Increasing indices: the points of a step are contiguous, so reduceat reduces each step.
    starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
    hit = ks[rows[starts]]
    feasible, lagrangian, max_charge, min_speed = summary
    feasible[hit] = True
    max_charge[hit] = np.maximum.reduceat(dsoc, starts)
    for j, mu in enumerate(mus):
        lagrangian[j, hit] = np.minimum.reduceat(cost - mu * dsoc, starts)
    # The smallest speeds, as _smallest_speeds orders them: engine max(ω, 0), MGs |ω|, unknown 0.
    srow = pts // n_t
    for r, comp in enumerate((ENG, MG1, MG2)):
        w = np.nan_to_num(speeds[comp].reshape(-1), nan=0.0)
        w = np.maximum(w, 0.0) if comp == ENG else np.abs(w)
        min_speed[r, hit] = np.minimum.reduceat(w[srow], starts)


def mode_summary(mode: OperatingMode, powertrain: Powertrain, demand: StepDemand, grid: ControlGrid, capacity_j: float,
                 mus: Sequence[float] | np.ndarray, chunk_points: int = 1_000_000,
                 distinct: tuple[np.ndarray, np.ndarray] | None = None) -> ModeSummary:
    """Per-step feasibility, Lagrangian minima and largest SoC gain of one mode, the demand as target.

    The same grid points as ``generate_candidates`` (traction steps at the
    demand; braking steps with every regeneration level of the mode merged),
    in the same chunks as the DP's (``candidates.mode_chunk_rows``), reduced
    without building the candidate set: only the feasible points' fuel and
    battery power are computed
    (:func:`~hevpg_modes.energy.mode_evaluation.evaluate_mode_lean`).  Equal
    to :func:`reference_mode_summary`, bit for bit.

    Parameters
    ----------
    mode : OperatingMode
    powertrain : Powertrain
    demand : StepDemand
        Output speed [rad/s] and torque demand [N m] of every step.
    grid : ControlGrid
    capacity_j : float
        Battery capacity [J] (SoC change = -battery energy / capacity).
    mus : sequence of float
        Multipliers [g per unit SoC].
    chunk_points : int
        Grid points per call of ``evaluate_mode_lean`` (bounds memory).
    distinct : (ndarray, ndarray), optional
        ``distinct_demands`` of ``demand``, when the caller summarises many
        modes on it (computed here when not given).

    Returns
    -------
    ModeSummary
    """
    # A step's summary depends on its demand alone: steps of bit-identical demand (standstill above
    # all: 7 % of US06, 18 % of UDDS) are evaluated once, with the very same arithmetic.
    first, inverse = distinct_demands(demand) if distinct is None else distinct
    w_out = demand.output_speed_rad_s[first]
    t_dem = demand.output_torque_demand_nm[first]
    dt = float(demand.dt_s)
    n = w_out.size
    summary = (np.zeros(n, dtype=bool), np.full((len(mus), n), np.inf), np.full(n, -np.inf), np.zeros((3, n)))
    per_row = points_per_row(mode, grid)
    for ks, rows, brake_frac in mode_chunk_rows(mode, t_dem < 0.0, grid, chunk_points):
        pts, fuel, power, speeds, n_t = evaluate_mode_lean(mode, powertrain, w_out[rows], t_dem[rows], grid,
                                                           brake_frac=brake_frac)
        _reduce_points(summary, ks, pts, fuel, power, speeds, n_t, per_row * (rows.size // ks.size), dt,
                       capacity_j, mus)
    feasible, lagrangian, max_charge, min_speed = summary
    ratio = mode_reference_speeds(mode, np.ones(1))[0]
    return ModeSummary(feasible[inverse], lagrangian[:, inverse], max_charge[inverse], min_speed[:, inverse],
                       reference_ratio=ratio)


def distinct_demands(demand: StepDemand) -> tuple[np.ndarray, np.ndarray]:
    """The first step of each distinct (output speed, torque demand), in step order, and each step's distinct demand.

    Distinct by bits, not by value (0.0 and -0.0 stay apart), so a step and
    its representative see the same arithmetic.

    Parameters
    ----------
    demand : StepDemand

    Returns
    -------
    first, inverse : numpy.ndarray of int
        ``first[inverse]`` is, for every step, a step of the same demand.
    """
    bits = np.stack([np.asarray(demand.output_speed_rad_s, dtype=float),
                     np.asarray(demand.output_torque_demand_nm, dtype=float)], axis=1).view(np.int64)
    _, first, inverse = np.unique(bits, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    return first[order], rank[inverse.reshape(-1)]


def _reference_reduce_rows(summary, ks, res, dt, capacity_j, mus) -> None:
    """Fold one chunk of grid points (rows = steps ``ks``) into ``summary`` = (feasible, lagrangian, max_charge, min_speed)."""
    fuel, power = res["fuel_rate_g_s"], res["battery_power_w"]
    finite = np.isfinite(fuel)
    rows = np.nonzero(finite)[0]
    if rows.size == 0:
        return
    cost = fuel[finite] * dt
    dsoc = -power[finite] * (dt / capacity_j)
    # Row-major order: the points of a row are contiguous, so reduceat reduces each row.
    starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
    hit = ks[rows[starts]]
    feasible, lagrangian, max_charge, min_speed = summary
    feasible[hit] = True
    max_charge[hit] = np.maximum.reduceat(dsoc, starts)
    for j, mu in enumerate(mus):
        lagrangian[j, hit] = np.minimum.reduceat(cost - mu * dsoc, starts)
    rows_hit = rows[starts]
    for r, w in enumerate(_smallest_speeds(res, finite)):
        min_speed[r, hit] = w[rows_hit]


def reference_mode_summary(mode: OperatingMode, powertrain: Powertrain, demand: StepDemand, grid: ControlGrid, capacity_j: float,
                 mus: Sequence[float] | np.ndarray, chunk_points: int = 1_000_000) -> ModeSummary:
    """The summary as 0.2 computed it (the full candidate grid of ``evaluate_mode``): the reference of the tests and the benchmark.

    Same parameters and result as :func:`mode_summary`, which must equal it
    (or bound it from below).

    The same grid points as ``generate_candidates`` (traction steps at the
    demand; braking steps with every regeneration level of the mode merged),
    reduced without building the candidate set.

    Parameters
    ----------
    mode : OperatingMode
    powertrain : Powertrain
    demand : StepDemand
        Output speed [rad/s] and torque demand [N m] of every step.
    grid : ControlGrid
    capacity_j : float
        Battery capacity [J] (SoC change = -battery energy / capacity).
    mus : sequence of float
        Multipliers [g per unit SoC].
    chunk_points : int
        Grid points per call of ``evaluate_mode`` (bounds memory).

    Returns
    -------
    ModeSummary
    """
    w_out = demand.output_speed_rad_s
    t_dem = demand.output_torque_demand_nm
    dt = float(demand.dt_s)
    n = w_out.size
    summary = (np.zeros(n, dtype=bool), np.full((len(mus), n), np.inf), np.full(n, -np.inf), np.zeros((3, n)))
    # The DP's own chunking (candidates.iter_mode_chunks), reduced at once instead of stored.
    for ks, res in iter_mode_chunks(mode, powertrain, w_out, t_dem, t_dem < 0.0, grid, chunk_points):
        _reference_reduce_rows(summary, ks, res, dt, capacity_j, mus)
    ratio = mode_reference_speeds(mode, np.ones(1))[0]
    return ModeSummary(*summary, reference_ratio=ratio)


def _lean(mode: OperatingMode) -> OperatingMode:
    """The mode without its exact (sympy) matrices: what evaluation needs, cheap to pickle."""
    return replace(mode, relations=replace(mode.relations, speed_matrix_exact=None, torque_matrix_exact=None))


def key_relations(keys: Sequence[tuple], inertias: tuple, max_dof: int) -> tuple[list[_KeyRelations], dict[str, OperatingMode]]:
    """Worker task: the operating modes of each key, as relation keys, and each distinct mode once.

    Parameters
    ----------
    keys : sequence of tuple
        Column-space keys.
    inertias : tuple of Fraction
        Component inertias [kg m^2].
    max_dof : int

    Returns
    -------
    list, dict
        Per key: a list of ``(relation key, engine_on, mode_type)``; and
        relation key -> the mode (without its exact matrices).
    """
    per_key: list[_KeyRelations] = []
    modes: dict[str, OperatingMode] = {}
    for key in keys:
        rows: _KeyRelations = []
        for mode in key_modes(tuple(key), tuple(inertias), int(max_dof)):
            rk = relation_key(mode)
            if rk not in modes:
                modes[rk] = _lean(mode)
            rows.append((rk, mode.engine_on, mode.mode_type))
        per_key.append(rows)
    return per_key, modes


def summary_inputs(cycles: Sequence[DriveCycle], grid_name: str | ControlGrid, soc_final: str,
                   powertrain: Powertrain | None = None) -> tuple[Powertrain, ControlGrid, np.ndarray, list[StepDemand]]:
    """What every summary of a run is computed from besides its mode.

    Parameters
    ----------
    cycles : sequence of DriveCycle
    grid_name : str or ControlGrid
    soc_final : {"sustain", "free"}
    powertrain : Powertrain, optional
        Default: the bundled thesis vehicle.

    Returns
    -------
    powertrain, grid, mus, demands
        The powertrain, the control grid, the multipliers [g per unit SoC]
        and the step demand of each cycle.
    """
    pt = load_powertrain() if powertrain is None else powertrain
    battery = pt.battery
    rate = equivalence_g_per_j(battery, pt.initial_soc) * battery_energy_j(1.0, 0.0, battery)
    mus = rate * np.asarray(mu_scales(soc_final))
    return pt, resolve_grid(grid_name), mus, [step_demand(c, pt) for c in cycles]


def summarise_modes(modes: Sequence[OperatingMode], cycles: Sequence[DriveCycle], grid_name: str | ControlGrid,
                    soc_final: str, powertrain: Powertrain | None = None) -> list[list[ModeSummary]]:
    """Worker task: the summaries of each mode on every cycle.

    Parameters
    ----------
    modes : sequence of OperatingMode
    cycles : sequence of DriveCycle
    grid_name : str or ControlGrid
    soc_final : {"sustain", "free"}
    powertrain : Powertrain, optional
        Default: the bundled thesis vehicle.

    Returns
    -------
    list of list of ModeSummary
        Per mode, one summary per cycle.
    """
    tune_worker_malloc()
    pt, grid, mus, demands = summary_inputs(cycles, grid_name, soc_final, powertrain)
    battery: Any = pt.battery  # energy-counting: the screening refuses any other battery (run.check_screen_options)
    cap = battery.capacity_j
    distinct = [distinct_demands(d) for d in demands]  # once per cycle, not once per mode
    return [[stored_summary(mode_summary(m, pt, d, grid, cap, mus, distinct=u)) for d, u in zip(demands, distinct)]
            for m in modes]


def summarise_keys(keys: Sequence[tuple], inertias: tuple, max_dof: int, cycles: Sequence[DriveCycle],
                   grid_name: str | ControlGrid, soc_final: str,
                   powertrain: Powertrain | None = None) -> list[list[tuple[str, bool, int | None, list[ModeSummary]]]]:
    """The modes of each key and their summaries on every cycle (both tasks in one process).

    Parameters
    ----------
    keys : sequence of tuple
        Column-space keys.
    inertias : tuple of Fraction
        Component inertias [kg m^2].
    max_dof : int
    cycles : sequence of DriveCycle
    grid_name : str or ControlGrid
    soc_final : {"sustain", "free"}
    powertrain : Powertrain, optional

    Returns
    -------
    list
        Per key: a list of ``(relation key, engine_on, mode_type, [ModeSummary per cycle])``.
    """
    per_key, modes = key_relations(keys, inertias, max_dof)
    order = list(modes)
    summ = dict(zip(order, summarise_modes([modes[rk] for rk in order], cycles, grid_name, soc_final, powertrain)))
    return [[(rk, on, mt, summ[rk]) for rk, on, mt in rows] for rows in per_key]
