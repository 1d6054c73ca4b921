"""Operating modes of a column-space key, and their per-step candidates computed once per distinct mode.

A mode's candidates depend only on its control relations (component-level
speed and torque maps, which speeds and torques are free) and on the engine
being fuelled, never on the layout it came from, so they are computed once
per distinct :func:`relation_key` for every design of every layout.  They
are computed with the demand of the cycle as the target torque, exactly as
:func:`~hevpg_modes.candidates.generate_candidates` does at every step where
some mode of the topology meets the demand; a design that meets the demand
at every step therefore has exactly these candidates.

The functions here are pure functions of picklable data (keys, cycle,
grid name, powertrain), so they run on any executor.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..candidates import (  # the per-mode steps of generate_candidates
    ModeCandidates,
    OperatingMode,
    _evaluate_all_steps,
    _mode_sets,
    resolve_grid,
    step_demand,
)
from ..classify import control_relations
from ..constants import ENG
from ..modes import MODE_TYPE_NAMES
from ..state_keys import classify_key

__all__ = ["ModeSummary", "key_modes", "relation_key", "mode_candidates", "summarise_keys", "mu_scales"]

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

    As :func:`~hevpg_modes.operating_modes.operating_modes` builds them from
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
    import sympy as sp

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


def mode_candidates(mode: OperatingMode, powertrain, demand, grid, chunk_points: int = 2_000_000) -> ModeCandidates:
    """Pareto-reduced candidates of one mode at every step, the demand as target.

    Parameters
    ----------
    mode : OperatingMode
    powertrain : Powertrain
    demand : StepDemand
    grid : ControlGrid
    chunk_points : int

    Returns
    -------
    ModeCandidates
    """
    t_dem = demand.output_torque_demand_nm
    blocks = _evaluate_all_steps(mode, powertrain, demand.output_speed_rad_s, t_dem.copy(), t_dem < 0.0, grid,
                                 chunk_points)
    return _mode_sets([mode], [blocks], [], True, False, demand.output_speed_rad_s)[0]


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
    """

    feasible: np.ndarray
    lagrangian: np.ndarray
    max_charge: np.ndarray


def _summary(mc: ModeCandidates, dt: float, capacity_j: float, mus: np.ndarray) -> ModeSummary:
    fuel = mc.data["fuel_rate_g_s"]
    power = mc.data["battery_power_w"]
    finite = np.isfinite(fuel)
    dsoc = np.where(finite, -power * (dt / capacity_j), 0.0)
    cost = np.where(finite, fuel * dt, np.inf)
    lag = np.stack([np.min(cost - mu * dsoc, axis=1) for mu in mus])
    return ModeSummary(finite.any(axis=1), lag, np.where(finite, dsoc, -np.inf).max(axis=1))


def summarise_keys(keys, inertias, max_dof, cycles, grid_name, soc_final, powertrain=None) -> list:
    """Worker task: the modes of each key and their summaries on every cycle.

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
        Default: the bundled thesis vehicle.

    Returns
    -------
    list
        Per key: a list of ``(relation key, engine_on, mode_type, [ModeSummary per cycle])``.
    """
    from ..accounting import battery_energy_j, equivalence_g_per_j
    from ..components.params import load_powertrain

    pt = load_powertrain() if powertrain is None else powertrain
    grid = resolve_grid(grid_name)
    battery = pt.battery
    rate = equivalence_g_per_j(battery, pt.initial_soc) * battery_energy_j(1.0, 0.0, battery)
    mus = rate * np.asarray(mu_scales(soc_final))
    demands = [step_demand(c, pt) for c in cycles]
    done: dict = {}
    out = []
    for key in keys:
        rows = []
        for mode in key_modes(tuple(key), tuple(inertias), int(max_dof)):
            rk = relation_key(mode)
            if rk not in done:
                done[rk] = [_summary(mode_candidates(mode, pt, d, grid), d.dt_s, battery.capacity_j, mus)
                            for d in demands]
            rows.append((rk, mode.engine_on, mode.mode_type, done[rk]))
        out.append(rows)
    return out
