"""Forward closed-loop simulation: driver, supervisor, inner controllers, clutches, gearbox.

The open equivalent of the thesis's dSPACE ASM software-in-the-loop check
(Rajput 2023, ch. 4): a driver follows the drive cycle, a supervisory
controller holds the optimal strategy (:mod:`hevpg_modes.policy`), inner
controllers drive the engine, MG1 and MG2, clutches synchronise and lock, and
the gearbox dynamics ``A Ω̇ = T`` close the loop.  See ``docs/simulation.md``.

Gearbox model
-------------
For a clutch state the admissible node speeds are ``ω_nodes = N ξ`` (``N``
from :func:`hevpg_modes.dynamics.kinematics`, extended to every node, held
nodes zero) and the dynamics are::

    G ξ̇ = Kᵀ T,    G = Nᵀ J N,    component accelerations = A* T,  A* = K G⁻¹ Kᵀ

with ``T = (T_out, T_e, T_mg1, T_mg2)`` the torques applied *to* the gearbox
(``T_out`` = road load and friction brake reflected to the output shaft) and
``J`` the node inertias: the thesis's I_e = 0.5, I_mg1 = I_mg2 = 0.2 kg m²,
the vehicle (m r² / i_fd²) on the output node, and a finite inertia
``free_node_inertia_kg_m2`` (default 0.01 kg m², a carrier with its planets)
on nodes without a component.  This ``A*`` is the thesis's eq. 3.17 (``A = M
A_o Mᵀ``), by the null-space route of MODE_TYPES.md, which the foundation
checks equal (the tests check it again for every clutch state simulated).
All matrices are floats, computed once per clutch state.

Integration is explicit Euler on ξ (torques held over a step), which makes
the mechanical energy balance exact when the work is counted at mid-step
speeds: ``½ξ₊ᵀGξ₊ - ½ξᵀGξ = Δt Tᵀ K (ξ + ξ₊)/2``.

Clutch model
------------
An explicit synchronisation rule (documented in ``docs/simulation.md``):
clutches leaving the state open at once (the speed space grows, no jump);
clutches entering it first *synchronise*: the state stays the intermediate one
(old ∩ new) while the MGs drive each slip speed to zero (a slip row with the
highest priority in the torque allocation, ``ṡ = -s/τ``); the clutch locks
when every slip is below ``sync_slip_rad_s``.  A synchronisation that has
not finished after ``sync_max_s`` is abandoned (the state stays the
intermediate one, the event is logged as ``abort``, and the supervisor may ask
again): a clutch never locks with a large slip.  At lock-up the speeds are
projected onto the new state conserving generalised momentum (``ξ₊ = G₊⁻¹
N₊ᵀ J N ξ``, the impulsive clutch torque), so the jump that remains is of the
order of the slip threshold and its (tiny) energy loss is booked as clutch
loss.  The output torque during synchronisation comes from
whatever is coupled in the intermediate state (MG2 in every preset), which is
how the torque interruption is filled.  The order of releases and engagements
of a shift is chosen by :func:`hevpg_modes.shifting.plan_shift` (never a
synchronisation in an under-actuated state when a fully actuated order
exists); a state whose synchronisation is abandoned ``max_sync_aborts`` times
in a row is not requested for ``blocked_mode_s``.

Supervisor additions
--------------------
Between the policy and the inner controllers: a requested mode whose tied
speeds are out of range is replaced by an executable engine-off mode, and an
engine start that can only be cranked through the wheels (an under-actuated
target state with the engine unfuelled) is deferred, at most
``start_deferral_s``, while the current engine-off mode can meet a driver
demand above ``start_deferral_demand_nm`` (:mod:`hevpg_modes.capability`).
An unfuelled engine never turns backwards (an impulse stops it at zero).

Inner controllers
-----------------
A resolved-acceleration torque allocation, exact for every mode type: the
engine gets its torque command (rate-limited, clipped to its full-load curve,
zero when unfuelled) and the MG torques solve, by bounded weighted least
squares, the rows the clutch state leaves independent: the slips being
synchronised, the output (the torque delivered to the vehicle; while braking
the vehicle's deceleration with the friction brake as one more unknown), the
engine speed loop -- a PI in acceleration form wherever the engine speed is
free, which in a split mode is MG1 regulating the engine speed while MG2
fills the remaining wheel torque -- and MG speed set-points in 3-DoF states.
Where the MGs are redundant (2EV, a fixed gear with two MGs) the least-norm
split from the policy's MG torques is used.  Weights only matter when an MG
saturates: a fuelled engine near its speed limits or an engine at rest is
critical, the output comes next, engine speed changes and synchronisations
last.  MGs that idle in the state act only on their own rows, and couplings
that exist only through the inertia of component-free nodes are not used.
See ``docs/simulation.md`` §5.

References
----------
.. [1] D. Rajput, "Optimal Transmission System for Energy-Efficient Hybrid
   Electrified Powertrains", PhD thesis, Coventry University, 2023,
   eq. (3.11)-(3.17), ch. 4 (SIL check), Table 4.1.
.. [2] X. Zhang, H. Peng, J. Sun, "A near-optimal power management strategy
   for rapid component sizing of multimode power split hybrid vehicles",
   IEEE Trans. Control Syst. Technol. 23(2), 2015 (automated modelling).
"""

from __future__ import annotations

import math
import time as _time
from itertools import product
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np
import pandas as pd
import sympy as sp

from .classify import classify_state
from .dynamics import kinematics, node_inertias
from .accounting import equivalent_fuel_g
from .thesis_tables import thesis_table_4_1
from .constants import ENG, KMH, MG1, MG2, OUT, THESIS_PRESETS
from .errors import HevpgError, SimulationError
from .policy import Policy, SetPoint
from .capability import capability_tables
from .shifting import actuation_deficit, plan_shift, shift_alternatives, simple_shift
from .topology import COMPONENTS, GROUND, Topology

__all__ = [
    "SimConfig",
    "SimResult",
    "Gearbox",
    "GearState",
    "simulate",
    "run_simulation",
    "simulate_all",
    "format_all_table",
    "policy_frame",
    "speed_tracking",
    "thesis_table_4_1",
    "SimulationError",
    "THESIS_PRESETS",
    "DEFAULT_DP_SHIFT_COST_G",
]





@dataclass(frozen=True)
class SimConfig:
    """Settings of the forward simulation (defaults: the tuning of ``docs/simulation.md``).

    Attributes
    ----------
    dt_s : float [s]
        Integration step (10 ms default; the thesis's ASM ran at 1 ms).
    free_node_inertia_kg_m2 : float [kg m²]
        Inertia of every gear node that carries no component.
    driver_time_constant_s : float [s]
        Proportional gain of the driver, ``K_p = m / τ`` [N/(m/s)].
    driver_integral_time_s : float [s]
        ``K_i = K_p / T_i``.
    driver_tracking_time_s : float [s]
        Back-calculation anti-windup time constant ``T_t``.
    engine_speed_gain_1_s, engine_speed_integral_1_s2 : float
        PI of the engine speed loop in acceleration form:
        ``ω̇* = ω̇_ff + k_p (ω* - ω) + k_i ∫(ω* - ω)`` (closed loop
        ``s² + k_p s + k_i``: 8 and 16 give a double pole at 4 rad/s).
    engine_speed_ramp_rad_s2 : float [rad/s²]
        Rate limit of the engine speed reference (engine starts and stops).
    sync_slip_rad_s : float [rad/s]
        Slip below which a synchronising clutch locks.
    sync_fine_band_rad_s : float [rad/s]
        Once a slip is this small, its row gets the critical weight: the
        last approach is precise and never overshoots through zero.
    sync_time_constant_s : float [s]
        Slip decay ``ṡ = -s / τ`` during synchronisation ...
    sync_accel_max_rad_s2 : float [rad/s²]
        ... bounded by this slip acceleration.
    sync_max_s : float [s]
        Longest synchronisation; then it is abandoned (never a lock with a
        large slip).
    min_mode_dwell_s : float [s]
        Shortest time between two clutch-state requests accepted.
    engine_accel_max_rad_s2 : float [rad/s²]
        Bound on the engine acceleration the speed loop asks for.
    speed_row_weight : float
        Weight of the engine-speed row when it is critical (a fuelled engine
        within ``critical_margin_rad_s`` of its minimum or maximum speed, or a
        stopped engine that must not be spun backwards): above the output
        torque (weight 1) when the MGs saturate.
    relaxed_row_weight, slip_row_weight : float
        Weights of the engine-speed row otherwise and of the slip rows: far
        below the output torque, so that with saturated MGs an engine speed
        change or a synchronisation takes longer rather than costing wheel
        torque (with unsaturated MGs every row is met exactly).
    crank_escalate_s : float [s]
        A start not finished after this long gets the critical weight.
    idle_spin_down_1_s : float [1/s]
        An MG that idles in the current state is brought to rest with
        ``ω̇ = -k ω`` (bounded at 100 rad/s²), as an inverter would.
    engine_rest_band_rad_s : float [rad/s]
        Below this speed an unfuelled engine's speed row is critical (it is
        held at rest, or cranked from rest, and never spun backwards).
    crank_row_weight : float
        Weight of the engine-speed row while an engine is being cranked: a
        start must finish (the supervisor wants the engine's torque) but not
        by taking torque from the wheels, so on a par with the output.
    engine_torque_weight : float
        Cost of moving the engine torque away from its command, relative to
        1 for an MG: the engine keeps its command unless an MG saturates.
    braking_row_weight : float
        Weight of the output row while braking (the friction brakes take
        whatever regeneration does not); 1 = as while driving, which keeps
        regeneration ahead of synchronisations.
    friction_brake_weight : float
        Cost of friction-brake torque relative to 1 for an MG torque: while
        braking the brake is an unknown of the allocation, used where
        regeneration cannot take the demand.
    regen_row_weight : float
        While braking, weight of "the MGs alone give the deceleration": below
        the other rows (a synchronisation or the engine speed come first);
        the friction brake supplies what regeneration does not.
    hold_row_weight : float
        Weight of the output row while the brakes hold the car at rest
        (whatever torque the MGs put on the output is held).
    critical_margin_rad_s : float [rad/s]
    engine_torque_rate_nm_s : float [N m/s]
        Rate limit of the engine torque command.
    supervisor_period_s : float [s]
        The supervisor is evaluated every this many seconds (a soft ECU task
        rate); its inputs (speed, torque demand) are low-pass filtered with
        the same time constant for the state-feedback map.
    soc_update_s : float [s]
        Period at which the SoC seen by the supervisor is updated (the
        component models are evaluated in vectorised blocks of this length).
    start_deferral_s, start_deferral_demand_nm : float [s], float [N m]
        Engine-start deferral: a requested engine start that has to be cranked
        in an under-actuated state (:func:`hevpg_modes.shifting.actuation_deficit`
        > 0 with the engine unfuelled: the crank torque can only come out of the
        wheel torque, e.g. 2PG-2's ``none``) waits in the current engine-off
        mode while the driver asks for more than ``start_deferral_demand_nm``
        and that mode can deliver it (:mod:`hevpg_modes.capability`), for at
        most ``start_deferral_s``; 0 disables it.
    shift_planning : bool
        Order the clutch releases and engagements of a shift by
        :func:`hevpg_modes.shifting.plan_shift` (no synchronisation in an
        under-actuated state); ``False``: release all, then engage all.
    max_sync_aborts, blocked_mode_s : int, float [s]
        A clutch state whose synchronisation is abandoned this many times in a
        row is not requested again for ``blocked_mode_s`` (the supervisor falls
        back to its most used executable engine-off mode).
    """

    dt_s: float = 0.01
    free_node_inertia_kg_m2: float = 0.01
    driver_time_constant_s: float = 0.5
    driver_integral_time_s: float = 2.0
    driver_tracking_time_s: float = 0.5
    engine_speed_gain_1_s: float = 8.0
    engine_speed_integral_1_s2: float = 16.0
    engine_speed_ramp_rad_s2: float = 100.0
    engine_accel_max_rad_s2: float = 300.0
    sync_slip_rad_s: float = 0.5
    sync_fine_band_rad_s: float = 15.0
    sync_time_constant_s: float = 0.08
    sync_accel_max_rad_s2: float = 400.0
    sync_max_s: float = 3.0
    min_mode_dwell_s: float = 0.5
    speed_row_weight: float = 1000.0
    relaxed_row_weight: float = 1e-3
    crank_row_weight: float = 1.0
    crank_escalate_s: float = 0.5
    engine_rest_band_rad_s: float = 5.0
    idle_spin_down_1_s: float = 1.0
    critical_margin_rad_s: float = 25.0
    braking_row_weight: float = 1.0
    hold_row_weight: float = 1e-4
    friction_brake_weight: float = 1e4
    regen_row_weight: float = 1e-4
    engine_torque_weight: float = 1e4
    engine_torque_rate_nm_s: float = 300.0
    supervisor_period_s: float = 0.1
    slip_row_weight: float = 1e-3
    soc_update_s: float = 1.0
    start_deferral_s: float = 8.0
    start_deferral_demand_nm: float = 40.0
    shift_planning: bool = True
    max_sync_aborts: int = 4
    blocked_mode_s: float = 5.0

    def __post_init__(self):
        for key in ("dt_s", "free_node_inertia_kg_m2", "driver_time_constant_s", "driver_integral_time_s",
                    "driver_tracking_time_s", "sync_slip_rad_s", "sync_time_constant_s", "sync_max_s",
                    "soc_update_s", "engine_speed_ramp_rad_s2"):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise SimulationError(f"SimConfig.{key} must be a positive number, got {value!r}")
        if self.dt_s > 0.1:
            raise SimulationError(f"SimConfig.dt_s = {self.dt_s} s is too coarse; use at most 0.1 s")
        if self.sync_time_constant_s < 2 * self.dt_s:
            raise SimulationError(
                f"SimConfig.sync_time_constant_s ({self.sync_time_constant_s} s) must be at least 2 dt_s "
                f"({2 * self.dt_s} s) for a stable slip loop"
            )


# ---------------------------------------------------------------------------
# Gearbox dynamics per clutch state (numeric, computed once)
# ---------------------------------------------------------------------------


@dataclass(eq=False)
class GearState:
    """Numeric dynamics of one clutch state.

    Attributes
    ----------
    clutches : tuple of str
    label : str
    node_map : ndarray (n_nodes, n_free)
        Node speeds = ``node_map @ ξ`` (held nodes: zero rows).
    K : ndarray (4, n_free)
        Component speeds (output, engine, mg1, mg2) = ``K @ ξ``.
    G, G_inv : ndarray (n_free, n_free)
        ``Nᵀ J N`` and its inverse.
    Phi : ndarray (n_free, 4)
        ``ξ̇ = Phi @ T``.
    A_star : ndarray (4, 4)
        ``K G⁻¹ Kᵀ``: component accelerations per component torque.
    active : tuple of bool
        Per component, from the exact classification (MODE_TYPES.md).
    mode_type : int or None
    engine_free : bool
        The engine speed is not tied to the output speed.
    tied_ratio : tuple of float or None
        Per component: speed / output speed when tied to the output, else None.
    """

    clutches: tuple
    label: str
    node_map: np.ndarray
    K: np.ndarray
    G: np.ndarray
    G_inv: np.ndarray
    Phi: np.ndarray
    A_star: np.ndarray
    active: tuple
    mode_type: int | None
    engine_free: bool
    tied_ratio: tuple
    locked: tuple
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def n_free(self) -> int:
        return self.K.shape[1]

    def kinetic_energy_j(self, xi: np.ndarray) -> float:
        """``½ ξᵀ G ξ`` [J]."""
        return 0.5 * float(xi @ self.G @ xi)


def _rank(m: np.ndarray, tol: float = 1e-9) -> int:
    if m.size == 0:
        return 0
    return int(np.linalg.matrix_rank(m, tol=tol * max(1.0, float(np.abs(m).max()))))


class Gearbox:
    """Numeric gearbox dynamics of a topology, one :class:`GearState` per clutch state (cached).

    Parameters
    ----------
    topology : Topology
    free_node_inertia_kg_m2 : float [kg m²]
        Inertia of nodes without a component (finite-inertia form).
    """

    def __init__(self, topology: Topology, free_node_inertia_kg_m2: float = 0.01):
        self.topology = topology
        self.free_node_inertia_kg_m2 = float(free_node_inertia_kg_m2)
        eps = sp.nsimplify(self.free_node_inertia_kg_m2)
        self.nodes = topology.nodes
        self.node_index = {n: i for i, n in enumerate(self.nodes)}
        self.J = np.array([float(v) for v in node_inertias(topology, free_node_inertia=eps)])
        self.vehicle_inertia_kg_m2 = float(topology.inertias_kg_m2["output"])
        self._states: dict[tuple, GearState] = {}
        self._projections: dict[tuple, np.ndarray] = {}

    def state(self, clutches: Sequence[str]) -> GearState:
        """Dynamics of the state with these clutches engaged."""
        key = tuple(sorted(set(clutches)))
        if key in self._states:
            return self._states[key]
        kin = kinematics(self.topology, key)
        n_free = kin.N.shape[1]
        node_map = np.zeros((len(self.nodes), n_free))
        N = np.array(kin.N.tolist(), dtype=float).reshape(len(kin.groups), n_free)
        for g, members in enumerate(kin.groups):
            for node in members:
                node_map[self.node_index[node]] = N[g]
        K = np.array(kin.K.tolist(), dtype=float).reshape(4, n_free)
        if n_free == 0:
            raise SimulationError(f"clutch state {'+'.join(key) or 'none'} locks the whole gearbox")
        G = node_map.T @ (self.J[:, None] * node_map)
        G_inv = np.linalg.inv(G)
        Phi = G_inv @ K.T
        A_star = K @ Phi
        cls = classify_state(self.topology, key)
        locked = tuple(bool(cls.locked[c]) for c in COMPONENTS)
        active = tuple(bool(cls.active[c]) for c in COMPONENTS)
        out = K[OUT]
        ties = []
        for i in range(4):
            row = K[i]
            if not np.any(np.abs(out) > 1e-12):
                ties.append(None)
            elif _rank(np.vstack([out, row])) <= 1:
                j = int(np.argmax(np.abs(out)))
                ties.append(float(row[j] / out[j]))
            else:
                ties.append(None)
        state = GearState(
            clutches=key, label="+".join(key) if key else "none", node_map=node_map, K=K, G=G, G_inv=G_inv,
            Phi=Phi, A_star=A_star, active=active, mode_type=cls.mode_type, engine_free=ties[ENG] is None,
            tied_ratio=tuple(ties), locked=locked,
        )
        self._states[key] = state
        return state

    def projection(self, old: GearState, new: GearState) -> np.ndarray:
        """Matrix taking ξ of ``old`` to ξ of ``new`` conserving generalised momentum.

        ``ξ_new = G_new⁻¹ N_newᵀ J N_old ξ_old``: the J-weighted least-squares
        fit of the new admissible speeds to the old node speeds, which is what
        an impulsive clutch torque does at lock-up; exact (no jump) when the
        old speeds are admissible in the new state (a clutch opening).
        """
        key = (old.clutches, new.clutches)
        if key not in self._projections:
            self._projections[key] = new.G_inv @ new.node_map.T @ (self.J[:, None] * old.node_map)
        return self._projections[key]

    def slip_row(self, state: GearState, clutch: str) -> np.ndarray:
        """Row giving the slip speed ``ω_u - ω_v`` (or ``ω_u`` for a brake) of a clutch in ``state``."""
        a, b = self.topology.clutches[clutch]
        row = state.node_map[self.node_index[a]].copy()
        if b != GROUND:
            row = row - state.node_map[self.node_index[b]]
        return row

    def node_speeds(self, state: GearState, xi: np.ndarray) -> np.ndarray:
        """Speed of every node [rad/s]."""
        return state.node_map @ xi


# ---------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class SimResult:
    """Result of :func:`simulate`.

    Attributes
    ----------
    frame : pandas.DataFrame
        One row per integration step (units in the column names); the columns
        of the ``hevpg dp`` frame plus ``ref_speed_m_s``, ``speed_error_kmh``,
        ``requested_state``, ``synchronising``, ``wheel_force_demand_n``.
    summary : dict
        Speed tracking, torque tracking, fuel, SoC, clutch events, energy
        balance, runtime (see :meth:`to_dict`).
    events : pandas.DataFrame
        One row per clutch event (release, lock, abort) with the speed
        jump and energy loss at that instant.
    energy : dict
        Energy flows over the cycle [J] and the balance closure.
    """

    frame: pd.DataFrame
    summary: dict
    events: pd.DataFrame
    energy: dict

    def to_dict(self) -> dict:
        """The summary (the ``hevpg simulate --json`` object)."""
        return dict(self.summary)

    def to_frame(self, every_s: float | None = None) -> pd.DataFrame:
        """The time series, optionally thinned to one row every ``every_s`` seconds."""
        if every_s is None:
            return self.frame
        t = self.frame["time_s"].to_numpy()
        dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
        stride = max(1, int(round(every_s / dt)))
        return self.frame.iloc[::stride].reset_index(drop=True)


def speed_tracking(frame: pd.DataFrame, shortfall_tol_nm: float = 1.0, recover_kmh: float = 0.5) -> dict:
    """Speed-tracking statistics, over the whole cycle and over the followable time.

    A *shortfall episode* starts at a step where the powertrain delivers less
    than the driver demands by more than ``shortfall_tol_nm`` and lasts until
    the speed error is back below ``recover_kmh``.  The rest of the time the
    powertrain can follow the cycle; the RMS over it measures the controllers,
    the RMS over the whole cycle also the vehicle's lack of torque.

    Returns
    -------
    dict
        ``speed_rms_kmh``, ``speed_max_error_kmh``, ``speed_rms_followable_kmh``,
        ``speed_max_error_followable_kmh``, ``followable_fraction``,
        ``shortfall_s`` (time with a shortfall), ``shortfall_episode_s``.
    """
    err = frame["speed_error_kmh"].to_numpy(dtype=float)
    short = frame["shortfall_nm"].to_numpy(dtype=float) > shortfall_tol_nm
    t = frame["time_s"].to_numpy(dtype=float)
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    episode = np.zeros(err.size, dtype=bool)
    inside = False
    for i in range(err.size):
        if short[i]:
            inside = True
        elif inside and abs(err[i]) < recover_kmh:
            inside = False
        episode[i] = inside
    follow = ~episode
    rms = float(np.sqrt(np.mean(err ** 2))) if err.size else 0.0
    rms_f = float(np.sqrt(np.mean(err[follow] ** 2))) if follow.any() else float("nan")
    return {
        "speed_rms_kmh": rms,
        "speed_max_error_kmh": float(np.max(np.abs(err))) if err.size else 0.0,
        "speed_rms_followable_kmh": rms_f,
        "speed_max_error_followable_kmh": float(np.max(np.abs(err[follow]))) if follow.any() else float("nan"),
        "followable_fraction": float(follow.mean()) if err.size else 1.0,
        "shortfall_s": float(short.sum() * dt),
        "shortfall_episode_s": float(episode.sum() * dt),
    }


# ---------------------------------------------------------------------------
# The simulation
# ---------------------------------------------------------------------------


def _tabulate(fn, lo: float, hi: float, step: float) -> tuple[float, float, list]:
    grid = np.arange(lo, hi + step, step)
    with np.errstate(invalid="ignore"):
        values = np.nan_to_num(np.asarray(fn(grid), dtype=float), nan=0.0)
    return lo, step, values.tolist()


def _interp(table, x: float) -> float:
    lo, step, values = table
    f = (x - lo) / step
    if f <= 0:
        return values[0]
    i = int(f)
    if i >= len(values) - 1:
        return values[-1]
    r = f - i
    return values[i] + r * (values[i + 1] - values[i])


class _Allocator:
    """Cached least-norm torque allocation for (state, rows, unknowns)."""

    def __init__(self, gearbox: Gearbox, config: SimConfig, inertias: dict):
        self.gb = gearbox
        self.cfg = config
        self.row_cache: dict = {}
        self.solve_cache: dict = {}
        self.weight_cache: dict = {}
        self.elim_cache: dict = {}
        # the same gearbox with 100 times lighter component-free nodes, to tell ε-only couplings
        self.probe = Gearbox(gearbox.topology, gearbox.free_node_inertia_kg_m2 / 100.0)
        self.scale = {"eng": inertias["engine"] * config.speed_row_weight,
                      "eng_relaxed": inertias["engine"] * config.relaxed_row_weight,
                      "eng_crank": inertias["engine"] * config.crank_row_weight,
                      "idle": inertias["mg1"] * config.relaxed_row_weight,
                      "mg1": inertias["mg1"] * config.relaxed_row_weight,
                      "mg2": inertias["mg2"] * config.relaxed_row_weight,
                      "slip": inertias["engine"] * config.slip_row_weight,
                      "slip_fine": inertias["engine"] * config.speed_row_weight}

    def rows(self, state: GearState, sync: tuple, want_engine: bool, want_mgs: bool, critical: str,
             braking: str = "drive", fine_sync: bool = False):
        """Rows (in torque space, scaled) chosen by priority and rank; cached."""
        key = (state.clutches, sync, want_engine, want_mgs, critical, braking, fine_sync)
        hit = self.row_cache.get(key)
        if hit is not None:
            return hit
        names, xi_rows, t_rows, probe_rows = [], [], [], []
        probe = self.probe.state(state.clutches)

        def add(name, xi_row, fn, always=False):
            trial = np.vstack(xi_rows + [xi_row]) if xi_rows else xi_row[None, :]
            if always or _rank(trial) > len(xi_rows):
                names.append(name)
                xi_rows.append(xi_row)
                t_rows.append(fn(state))
                probe_rows.append(fn(probe))

        slip_scale = self.scale["slip_fine" if fine_sync else "slip"]
        for clutch in sync:
            srow = self.gb.slip_row(state, clutch)
            if np.any(np.abs(srow) > 1e-12):
                add("slip:" + clutch, srow, lambda st, r=srow: slip_scale * (r @ st.Phi))
        J_veh = self.gb.vehicle_inertia_kg_m2
        out_w = {"drive": 1.0, "brake": self.cfg.braking_row_weight, "hold": self.cfg.hold_row_weight}[braking]
        if braking == "brake":
            # braking: the row is the vehicle's deceleration, J_veh ω̇_out = demand - road load, and the
            # friction brake (the output column) is an unknown too; regeneration is preferred (§5)
            add("out", state.K[OUT], lambda st: J_veh * st.A_star[OUT] * out_w, always=True)
        else:
            # the torque the gearbox delivers to the vehicle, J_veh ω̇_out - T_ext
            add("out", state.K[OUT], lambda st: (J_veh * st.A_star[OUT] - np.eye(4)[OUT]) * out_w, always=True)
        if want_engine and not state.locked[ENG]:
            add("eng", state.K[ENG], lambda st: self.scale[critical] * st.A_star[ENG])
        if want_mgs:
            for i, name in ((MG1, "mg1"), (MG2, "mg2")):
                if state.active[i] and not state.locked[i]:
                    add(name, state.K[i], lambda st, i=i, name=name: self.scale[name] * st.A_star[i])
        if not sync:
            # an MG that idles (decoupled, e.g. on a gear with a free carrier) is spun down to
            # rest by its own inverter instead of coasting wherever the ε-inertia takes it
            for i, name in ((MG1, "mg1"), (MG2, "mg2")):
                if not state.active[i] and not state.locked[i]:
                    add("idle:" + name, state.K[i], lambda st, i=i: self.scale["idle"] * st.A_star[i])
        if not state.active[ENG] and not state.locked[ENG]:
            # an engine that idles (decoupled) is brought to rest by an idling MG, if any
            add("idle:engine", state.K[ENG], lambda st: self.scale["idle"] * st.A_star[ENG])
        R_all = np.vstack(t_rows)
        # Couplings that exist only through the small inertia of component-free nodes (they shrink
        # with it: compared with a gearbox whose free nodes are 100 times lighter) are not used by
        # the allocation -- in the real, quasi-static gearbox they carry no torque.
        R_probe = np.vstack(probe_rows)
        eps_only = (np.abs(R_probe) < 0.05 * np.abs(R_all)) & (np.abs(R_all) > 0)
        eps_only[:, OUT] = False
        R_all = np.where(eps_only, 0.0, R_all)
        # the main allocation never sees the idle rows: only helpers act on them
        main = [j for j, n in enumerate(names) if not n.startswith("idle:")]
        R = R_all[main]
        mgs = [i for i in (MG1, MG2) if state.active[i] and not state.locked[i]]
        # Helpers: MGs that idle in this state (decoupled, e.g. on a gear whose carrier is free
        # until a clutch locks).  Their torque is set from their own rows only -- the slips while
        # synchronising, else spinning down -- and then held fixed in the main allocation, so
        # that the ε-inertia coupling of a free node is never used to push the wheels.
        helpers = [i for i in (MG1, MG2) if i not in mgs and not state.locked[i]]
        own = [j for j, n in enumerate(names) if n.startswith("slip:") or n.startswith("idle:")]
        helper = None
        if helpers and own:
            Hh = R_all[np.ix_(own, helpers)]
            if np.any(np.abs(Hh) > 1e-9):
                others = [i for i in range(4) if i not in helpers]
                helper = (np.array(helpers), np.array(own), np.array(others), np.linalg.pinv(Hh, rcond=1e-8),
                          R_all[np.ix_(own, others)])
        rank_mg = _rank(R[:, mgs]) if mgs else 0
        engine_needed = _rank(R[:, mgs + [ENG]]) > rank_mg if not state.locked[ENG] else False
        hit = (tuple(names), R, tuple(mgs), engine_needed, helper, np.array(main), tuple(names[j] for j in main))
        weights = np.ones(4)
        weights[OUT] = self.cfg.friction_brake_weight
        if not engine_needed:
            # the engine follows its command; it gives way (torque reduced) only when the MGs
            # saturate, e.g. MG1 unable to react its torque at high speed
            weights[ENG] = self.cfg.engine_torque_weight
        self.weight_cache[key] = weights
        self.row_cache[key] = hit
        return hit

    def eliminate_brake(self, key, R: np.ndarray, names: tuple):
        """The rows other than the braking row with the brake (output column) eliminated by it; cached."""
        hit = self.elim_cache.get(key)
        if hit is None:
            i_out = names.index("out")
            others = np.array([j for j in range(R.shape[0]) if j != i_out], dtype=int)
            ratio = R[others, OUT] / R[i_out, OUT]
            R_red = R[others] - ratio[:, None] * R[i_out][None, :]
            R_red[:, OUT] = 0.0
            # plus the deceleration row with the brake released, at a low weight: the MGs
            # regenerate what the other rows leave them free to, the brake does the rest
            R_red = np.vstack([R_red, self.cfg.regen_row_weight * R[i_out]])
            key_red = key + ("brake-eliminated",)
            self.weight_cache[key_red] = self.weight_cache[key]
            hit = (i_out, others, ratio, R_red, key_red)
            self.elim_cache[key] = hit
        return hit

    def solver(self, key, R: np.ndarray, unknowns: tuple):
        skey = (key, unknowns)
        hit = self.solve_cache.get(skey)
        if hit is not None:
            return hit
        u = list(unknowns)
        fixed = [i for i in range(4) if i not in unknowns]
        H = R[:, u]
        F = R[:, fixed]
        if u:
            w_inv = 1.0 / self.weight_cache[key][u]
            HW = H * w_inv[None, :]
            L = HW.T @ np.linalg.pinv(HW @ H.T, rcond=1e-10)
        else:
            L = np.zeros((0, R.shape[0]))
        hit = (np.array(u, dtype=int), np.array(fixed, dtype=int), H, F, L)
        self.solve_cache[skey] = hit
        return hit


def simulate(topology: Topology, cycle, policy: Policy, powertrain=None, config: SimConfig | None = None,
             progress=None) -> SimResult:
    """Run the forward closed-loop simulation of a cycle under a policy.

    Parameters
    ----------
    topology : Topology
    cycle : DriveCycle
        Reference speed, linearly interpolated between samples.
    policy : Policy
        Supervisory controller (:class:`~hevpg_modes.policy.TimeTablePolicy`
        or :class:`~hevpg_modes.policy.StateFeedbackPolicy`).
    powertrain : Powertrain, optional
        Components (default: the bundled thesis vehicle).
    config : SimConfig, optional
    progress : callable, optional
        Called with the fraction done, about once a simulated second.

    Returns
    -------
    SimResult

    Notes
    -----
    Fuel is accounted as ``hevpg dp`` does: engine fuel plus the equivalent
    fuel of the net SoC change (:func:`hevpg_modes.accounting.equivalent_fuel_g`).
    """
    from .components.params import load_powertrain

    wall0 = _time.perf_counter()
    cfg = config or SimConfig()
    pt = powertrain or load_powertrain()
    veh, eng, mgs_models, bat = pt.vehicle, pt.engine, (pt.mg1, pt.mg2), pt.battery
    gb = Gearbox(topology, cfg.free_node_inertia_kg_m2)
    inertias = {k: float(v) for k, v in topology.inertias_kg_m2.items()}
    alloc = _Allocator(gb, cfg, inertias)

    dt = cfg.dt_s
    t_ref = np.asarray(cycle.time_s, dtype=float)
    v_ref_samples = np.asarray(cycle.speed_m_s, dtype=float)
    t0, t_end = float(t_ref[0]), float(t_ref[-1])
    n_steps = int(round((t_end - t0) / dt))
    cyc_dt = float(cycle.dt_s)
    slopes = np.diff(v_ref_samples) / cyc_dt
    v_list, a_list = v_ref_samples.tolist(), slopes.tolist()

    # vehicle constants (plain floats: the loop must not call numpy on scalars)
    m, r, fd = veh.mass_kg, veh.tyre_radius_m, veh.final_drive_ratio
    eta_fd = veh.final_drive_efficiency
    g = veh.gravity_m_s2
    if veh.uses_road_load_coefficients:
        rl_a, rl_b, rl_c = veh.road_load_a_n, veh.road_load_b_n_s_m, veh.road_load_c_n_s2_m2
    else:
        rl_a, rl_b = m * g * veh.rolling_resistance_coefficient, 0.0
        rl_c = 0.5 * veh.air_density_kg_m3 * veh.drag_coefficient * veh.frontal_area_m2
    grade = np.broadcast_to(np.asarray(cycle.grade_rad, dtype=float), t_ref.shape)
    grade_force = (m * g * np.sin(grade)).tolist()

    def resistance_n(v: float, k: int) -> float:
        f = rl_c * v * v + grade_force[k]
        if v > 1e-6:
            f += rl_a + rl_b * v
        return f

    kp_drv = m / cfg.driver_time_constant_s
    ki_drv = kp_drv / cfg.driver_integral_time_s
    tt_drv = cfg.driver_tracking_time_s
    J_veh = gb.vehicle_inertia_kg_m2
    w_to_v = r / fd

    eng_tmax = _tabulate(eng.max_torque_nm, 0.0, eng.max_speed_rad_s, 1.0)
    w_min_on, w_max_e = eng.min_speed_on_rad_s, eng.max_speed_rad_s
    mg_lim = [(mg.max_torque_nm_abs, mg.max_power_w, mg.min_speed_rad_s, mg.max_speed_rad_s) for mg in mgs_models]

    def mg_bound(i: int, w: float) -> float:
        tabs, pmax, wlo, whi = mg_lim[i]
        aw = abs(w)
        if aw * tabs > pmax:
            return pmax / aw
        return tabs

    # policy modes -> gear states; feasibility of the tied speeds
    modes = [(gb.state(c), on) for c, on in policy.modes]
    ev_order = sorted(range(len(modes)), key=lambda i: (modes[i][1], i))

    def speeds_ok(st: GearState, w_out: float, engine_on: bool = False) -> bool:
        """Speeds tied to the output within the components' ranges (a fuelled engine within its
        fuelled range)."""
        for c in (ENG, MG1, MG2):
            ratio = st.tied_ratio[c]
            if ratio is None or st.locked[c]:
                continue
            w = ratio * w_out
            if c == ENG:
                if w > w_max_e or (engine_on and w < w_min_on):
                    return False
            elif not (mg_lim[c - MG1][2] <= w <= mg_lim[c - MG1][3]):
                return False
        return True

    def feasible(i: int, w_out: float) -> bool:
        st, on = modes[i]
        return speeds_ok(st, w_out, on)

    # --- state
    state = gb.state(modes[0][0].clutches) if modes else gb.state(())
    xi = np.zeros(state.n_free)
    target = state
    syncing: tuple = ()
    sync_t0 = 0.0
    last_request_t = -1e9
    mode_idx = 0
    w_eng_ref = 0.0
    eng_int = 0.0
    drv_int = 0.0
    soc = float(pt.initial_soc)
    soc_seen = soc
    v_filt, tdem_filt = 0.0, 0.0
    prev_slips = None
    crank_t0 = t0
    sup_every = max(1, int(round(cfg.supervisor_period_s / dt)))
    sp_ = None
    policy.reset()
    t_e_cmd = 0.0
    plan: list = []
    shift_key: tuple = ((), ())
    shift_tries: dict[tuple, int] = {}
    aborts: dict[str, int] = {}
    blocked_until: dict[str, float] = {}

    # --- records
    cols = ["time_s", "ref_speed_m_s", "speed_m_s", "wheel_force_demand_n", "output_torque_demand_nm",
            "output_torque_nm", "brake_torque_nm", "shortfall_nm", "road_load_torque_nm", "engine_on",
            "engine_speed_rad_s", "engine_torque_nm", "mg1_speed_rad_s", "mg1_torque_nm", "mg2_speed_rad_s",
            "mg2_torque_nm", "output_speed_rad_s", "state_code", "request_code", "synchronising",
            "w_out_end", "w_e_end", "w_1_end", "w_2_end", "ext_torque_nm", "hold_loss_j", "engine_hold_loss_j",
            "engine_stop_torque_nm", "soc_seen"]
    rec = {c: np.zeros(n_steps) for c in cols}
    R_ = {c: rec[c] for c in cols}
    state_codes: dict[str, int] = {}
    events: list[dict] = []
    steps_per_chunk = max(1, int(round(cfg.soc_update_s / dt)))
    batt_power = np.zeros(n_steps)
    soc_trace = np.zeros(n_steps)
    chunk_start = 0
    clutch_loss = 0.0

    def code(label: str) -> int:
        if label not in state_codes:
            state_codes[label] = len(state_codes)
        return state_codes[label]

    def switch(new: GearState, kind: str, t: float, detail: str = "") -> None:
        nonlocal state, xi, clutch_loss
        old_nodes = gb.node_speeds(state, xi)
        ke0 = state.kinetic_energy_j(xi)
        w_old = state.K @ xi
        xi_new = gb.projection(state, new) @ xi
        w_new = new.K @ xi_new
        ke1 = new.kinetic_energy_j(xi_new)
        jump_nodes = np.abs(gb.node_speeds(new, xi_new) - old_nodes)
        loss = ke0 - ke1
        clutch_loss += loss
        events.append({
            "time_s": t, "kind": kind, "from": state.label, "to": new.label, "detail": detail,
            "max_component_speed_jump_rad_s": float(np.max(np.abs(w_new - w_old))),
            "max_node_speed_jump_rad_s": float(np.max(jump_nodes)),
            "vehicle_speed_jump_kmh": float(abs(w_new[OUT] - w_old[OUT]) * w_to_v * KMH),
            "energy_loss_j": float(loss),
            "sync_duration_s": float(t - sync_t0) if kind != "release" else 0.0,
        })
        state, xi = new, xi_new

    def finish_chunk(end: int) -> None:
        nonlocal soc, chunk_start, soc_seen
        if end <= chunk_start:
            return
        sl = slice(chunk_start, end)
        p = np.zeros(end - chunk_start)
        for i, (mg, wc, tc, we) in enumerate(((mgs_models[0], "mg1_speed_rad_s", "mg1_torque_nm", "w_1_end"),
                                              (mgs_models[1], "mg2_speed_rad_s", "mg2_torque_nm", "w_2_end"))):
            w_mid = 0.5 * (rec[wc][sl] + rec[we][sl])
            p += _mg_electrical(mg, w_mid, rec[tc][sl])
        batt_power[sl] = p
        dsoc = np.nan_to_num(bat.soc_change(soc, p, dt))
        soc_trace[sl] = soc + np.cumsum(dsoc) - dsoc
        soc = float(soc + dsoc.sum())
        soc_seen = soc
        chunk_start = end

    def advance(steps: list, t: float) -> tuple:
        """Open the clutches of the leading release steps; return the clutches to synchronise next."""
        nonlocal prev_slips, sync_t0
        while steps and steps[0].kind == "release":
            rel = steps.pop(0).clutches
            switch(gb.state(tuple(c for c in state.clutches if c not in rel)), "release", t, "+".join(rel))
        if not steps:
            return ()
        prev_slips = None
        sync_t0 = t
        return tuple(c for c in steps.pop(0).clutches if c not in state.clutches)

    def note_abort(st: GearState, t: float) -> None:
        """A synchronisation into ``st`` was abandoned: after ``max_sync_aborts`` in a row it is blocked."""
        count = aborts.get(st.label, 0) + 1
        aborts[st.label] = count
        if count >= cfg.max_sync_aborts:
            blocked_until[st.label] = t + cfg.blocked_mode_s
            aborts[st.label] = 0

    # engine-start deferral: what each policy mode can deliver at the output (hevpg_modes.capability)
    caps = {}
    if cfg.start_deferral_s > 0.0:
        top_w_out = 1.2 * max(float(np.max(v_ref_samples)), 1.0) / w_to_v
        caps = {(tab.clutches, tab.engine_on): tab for tab in capability_tables(topology, pt, top_w_out)}
    mode_of = {(st.clutches, on): i for i, (st, on) in enumerate(modes)}

    def cap_of(i: int, w_out: float) -> float:
        st, on = modes[i]
        tab = caps.get((st.clutches, on))
        return tab.max_output_torque(w_out) if tab is not None else -math.inf

    deferral = {"t0": None, "last": -1e9}

    def shift_states(target: GearState, w_out: float) -> list:
        """The states a shift from the current state to ``target`` (engine not running) stays in:
        those it synchronises in, and the target."""
        steps = plan_shift(gb.state, state.clutches, target.clutches, False, lambda x: speeds_ok(x, w_out)) \
            if cfg.shift_planning else simple_shift(state, target)
        clutches, visited = set(state.clutches), []
        for step in steps:
            if step.kind == "engage":
                visited.append(gb.state(tuple(sorted(clutches))))
                clutches |= set(step.clutches)
            else:
                clutches -= set(step.clutches)
        return visited + [target]

    def defer_start(req: int, t: float, w_out: float, w_e: float, demand_nm: float) -> int:
        """Engine-start deferral: a start that must be cranked in an under-actuated state (its crank
        torque comes out of the wheel torque) waits, in the current engine-off mode, for a moment of
        low demand -- as long as that mode can give the driver's torque, at most start_deferral_s in
        all (a start withdrawn and asked again within that time does not get a new allowance)."""
        st, on = modes[req]
        if w_min_on <= w_e <= w_max_e or t - deferral["last"] > cfg.start_deferral_s:
            deferral["t0"] = None  # the engine runs, or no start has been deferred for a while
        cur = mode_of.get((state.clutches, False))
        if not on or st is state or syncing or cur is None or modes[mode_idx][1]:
            # nothing to start, a shift under way, or a start (crank) already begun
            return req
        # the crank runs from the request on, through every state the shift visits
        if not any(actuation_deficit(x, engine_running=False) for x in shift_states(st, w_out)):
            return req
        if deferral["t0"] is None:
            deferral["t0"] = t
        if (t - deferral["t0"] < cfg.start_deferral_s and demand_nm > cfg.start_deferral_demand_nm
                and cap_of(cur, w_out) >= demand_nm and feasible(cur, w_out)):
            deferral["last"] = t
            return cur
        return req

    seg_last = len(v_list) - 2
    for k in range(n_steps):
        t = t0 + k * dt
        # ---- reference
        x = (t - t0) / cyc_dt
        seg = min(int(x), seg_last)
        a_ref = a_list[seg]
        v_ref = v_list[seg] + (x - seg) * a_ref
        w = state.K @ xi
        w_out, w_e, w_1, w_2 = float(w[0]), float(w[1]), float(w[2]), float(w[3])
        v = w_out * w_to_v
        # ---- driver: PI with feed-forward on the speed error, anti-windup by back-calculation
        err = v_ref - v
        f_ff = m * a_ref + resistance_n(v_ref, seg)
        f_cmd = f_ff + kp_drv * err + drv_int
        standstill = v_ref <= 1e-6 and v < 0.05
        if standstill:
            f_cmd = min(f_cmd, 0.0)
        t_dem = f_cmd * r / fd / (eta_fd if f_cmd >= 0 else 1.0 / eta_fd)
        # ---- supervisor
        alpha = dt / (cfg.supervisor_period_s + dt)
        v_filt += alpha * (v - v_filt)
        tdem_filt += alpha * (t_dem - tdem_filt)
        if k % sup_every == 0:
            sp_ = policy.setpoint(t, v_filt, tdem_filt, soc_seen)
        req = sp_.mode
        if not feasible(req, w_out) or blocked_until.get(modes[req][0].label, -1.0) > t:
            # out of range, or a state whose synchronisation keeps failing: the most used
            # executable engine-off mode instead
            req = next((i for i in ev_order if feasible(i, w_out)
                        and blocked_until.get(modes[i][0].label, -1.0) <= t), mode_idx)
        if cfg.start_deferral_s > 0.0:
            req = defer_start(req, t, w_out, w_e, t_dem)
        req_state, req_on = modes[req]
        if req_state is not target and t - last_request_t >= cfg.min_mode_dwell_s:
            if syncing:
                # a new request during synchronisation: the running one is abandoned
                _log_event(events, t, "abort", state, state, "+".join(syncing), sync_t0)
                syncing, plan = (), []
            last_request_t = t
            target = req_state
            shift_key = (state.clutches, target.clutches)
            if cfg.shift_planning:
                running = modes[req][1] and w_min_on <= w_e <= w_max_e and not state.locked[ENG]
                orders = shift_alternatives(gb.state, state.clutches, target.clutches, running,
                                            lambda st: speeds_ok(st, w_out))
                # a shift abandoned before is tried in its next order (a TCU's adaptation)
                plan = list(orders[shift_tries.get(shift_key, 0) % len(orders)])
            else:
                plan = simple_shift(state, target)
            syncing = advance(plan, t)
        if req_state is target:
            mode_idx = req
        if syncing:
            slips = [float(gb.slip_row(state, c) @ xi) for c in syncing]
            if prev_slips is None or len(prev_slips) != len(slips):
                prev_slips = slips
            # lock when every slip is inside the band, or has just crossed zero close to it (a step
            # of the integration can jump over the band)
            done = [c for c, sl, p in zip(syncing, slips, prev_slips)
                    if abs(sl) < cfg.sync_slip_rad_s or (sl * p <= 0.0 and abs(sl) < 4 * cfg.sync_slip_rad_s)]
            if len(done) == len(syncing):
                switch(gb.state(state.clutches + syncing), "lock", t, "+".join(syncing))
                syncing = advance(plan, t)
                slips = [float(gb.slip_row(state, c) @ xi) for c in syncing]
            elif done:
                # clutches lock one by one as they synchronise: the partly locked state may be the
                # one in which the others can be synchronised (e.g. an engine that can only be
                # stopped once its gear is coupled to the wheels)
                switch(gb.state(state.clutches + tuple(done)), "lock", t, "+".join(done))
                keep = [i for i, c in enumerate(syncing) if c not in done]
                syncing = tuple(syncing[i] for i in keep)
                slips = [slips[i] for i in keep]
            elif t - sync_t0 >= cfg.sync_max_s:
                _log_event(events, t, "abort", state, state, "+".join(syncing), sync_t0)
                note_abort(target, t)
                shift_tries[shift_key] = shift_tries.get(shift_key, 0) + 1
                syncing, plan = (), []
                target = state
            prev_slips = slips if syncing else None
            if not syncing and not plan and state is target:
                aborts.pop(target.label, None)
            # a lock may have changed the state: the speeds in its coordinates
            w = state.K @ xi
            w_out, w_e, w_1, w_2 = float(w[0]), float(w[1]), float(w[2]), float(w[3])
            v = w_out * w_to_v
        # ---- engine command
        # (during synchronisation mode_idx is already the target's: an engine that the target
        # stops is cut at once, one that it keeps running stays fuelled)
        engine_on = modes[mode_idx][1] and not state.locked[ENG]
        fuelled = engine_on and w_min_on <= w_e <= w_max_e and not state.locked[ENG]
        # an engine that no actuator reacts in this state (an intermediate state of a synchronisation,
        # an idle engine) is kept fuelled at zero torque rather than raced
        goal_te = max(sp_.engine_torque_nm, 0.0) if fuelled and state.active[ENG] else 0.0
        step_te = cfg.engine_torque_rate_nm_s * dt
        t_e_cmd = min(max(goal_te, t_e_cmd - step_te), t_e_cmd + step_te) if fuelled else 0.0
        if fuelled:
            t_e_max = _interp(eng_tmax, w_e)
            t_e = min(t_e_cmd, t_e_max)
        else:
            t_e_max, t_e = 0.0, 0.0
        # engine speed reference (free engine only)
        control_engine = state.engine_free and not state.locked[ENG] and state.active[ENG]
        if control_engine:
            if engine_on:
                goal = min(max(sp_.engine_speed_rad_s, w_min_on + 5.0), w_max_e - cfg.critical_margin_rad_s - 5.0)
                ff = sp_.engine_speed_rate_rad_s2
            else:
                goal, ff = 0.0, 0.0
            step = cfg.engine_speed_ramp_rad_s2 * dt
            if abs(goal - w_eng_ref) > step:
                w_eng_ref += step if goal > w_eng_ref else -step
                ff = (step if goal > w_eng_ref else -step) / dt
            else:
                w_eng_ref = goal
            e_w = w_eng_ref - w_e
            a_eng = ff + cfg.engine_speed_gain_1_s * e_w + cfg.engine_speed_integral_1_s2 * eng_int
            a_eng = min(max(a_eng, -cfg.engine_accel_max_rad_s2), cfg.engine_accel_max_rad_s2)
        else:
            w_eng_ref, e_w, a_eng = w_e, 0.0, 0.0
        # ---- torque allocation
        want_mgs = state.n_free >= 3
        margin = cfg.critical_margin_rad_s
        if not (engine_on and not fuelled and control_engine):
            crank_t0 = t
        # critical: a fuelled engine near its speed limits, an engine being cranked, an engine held at rest
        if fuelled:
            critical = "eng" if (w_e < w_min_on + margin or w_e > w_max_e - margin) else (
                "eng_crank" if w_e < w_eng_ref else "eng_relaxed")
        elif w_e > w_max_e - margin:
            critical = "eng"
        elif w_e < cfg.engine_rest_band_rad_s and (engine_on or w_eng_ref <= 0.0):
            # at rest or barely turning: held (or cranked from rest), never spun backwards
            critical = "eng"
        elif engine_on:
            # cranking: on a par with the wheels, but a start that has not finished within
            # crank_escalate_s takes priority (in a layout where the one coupled MG both drives and
            # cranks, an even split would never finish it)
            critical = "eng" if t - crank_t0 > cfg.crank_escalate_s else "eng_crank"
        else:
            critical = "eng_relaxed"
        t_road = resistance_n(v, seg) * r / fd
        stopped = w_out < 1e-3 and t_dem <= 0.0
        t_pt = 0.0 if stopped else t_dem
        # output row: driving, braking (friction brakes take what regeneration does not), or held
        # at rest by the brakes (any torque is held: synchronisations may use the MGs freely)
        braking = "hold" if stopped else ("brake" if t_pt < 0.0 else "drive")
        out_scale = {"drive": 1.0, "brake": cfg.braking_row_weight, "hold": cfg.hold_row_weight}[braking]
        # the last approach of a synchronisation is done at high priority (no overshoot through zero)
        fine_sync = bool(syncing) and ((prev_slips is not None and max(abs(x) for x in prev_slips)
                                        < cfg.sync_fine_band_rad_s) or w_e > w_max_e - cfg.critical_margin_rad_s)
        names, Rm, mg_idx, engine_needed, helper, main_rows, main_names = alloc.rows(
            state, syncing, control_engine, want_mgs, critical, braking, fine_sync)
        eng_scale = alloc.scale[critical]
        T = [-t_road, t_e, 0.0, 0.0]
        bounds_lo = [0.0, 0.0, -mg_bound(0, w_1), -mg_bound(1, w_2)]
        bounds_hi = [0.0, t_e_max, mg_bound(0, w_1), mg_bound(1, w_2)]
        u0 = [0.0, t_e, sp_.mg1_torque_nm, sp_.mg2_torque_nm]
        b = []
        for name in names:
            if name == "out":
                b.append(out_scale * (t_pt - t_road if braking == "brake" else t_pt))
            elif name == "eng":
                b.append(eng_scale * a_eng)
            elif name.startswith("slip:"):
                s = float(gb.slip_row(state, name[5:]) @ xi)
                acc = min(max(-s / cfg.sync_time_constant_s, -cfg.sync_accel_max_rad_s2),
                          cfg.sync_accel_max_rad_s2)
                b.append(alloc.scale["slip_fine" if fine_sync else "slip"] * acc)
            elif name.startswith("idle:"):
                w_idle = w_1 if name == "idle:mg1" else (w_2 if name == "idle:mg2" else w_e)
                b.append(alloc.scale["idle"] * min(max(-cfg.idle_spin_down_1_s * w_idle, -100.0), 100.0))
            elif name == "mg1":
                goal = sp_.mg1_speed_rad_s
                b.append(alloc.scale["mg1"] * (cfg.engine_speed_gain_1_s * (goal - w_1) if goal == goal else 0.0))
            else:
                goal = sp_.mg2_speed_rad_s
                b.append(alloc.scale["mg2"] * (cfg.engine_speed_gain_1_s * (goal - w_2) if goal == goal else 0.0))
        b = np.array(b)
        unknowns = list(mg_idx)
        if fuelled:
            unknowns.append(ENG)
        if helper is not None:
            h_idx, h_rows, h_others, h_pinv, h_R = helper
            base = np.array([T[0], t_e, u0[2], u0[3]])[h_others]
            th = h_pinv @ (b[h_rows] - h_R @ base)
            for j, i in enumerate(h_idx):
                T[i] = min(max(float(th[j]), bounds_lo[i]), bounds_hi[i])
        saturated = False
        brake = 0.0
        key = (state.clutches, syncing, control_engine, want_mgs, critical, braking, fine_sync)
        b_all = b
        b = b_all[main_rows]
        T_base = list(T)  # road load, engine command, helper torques
        if braking == "brake":
            # The friction brake can always meet the deceleration row, so that row is an equality:
            # the brake is eliminated with it, the MGs solve the other rows (the brake then never
            # serves a slip or the engine speed), and the brake follows.  If the MGs alone already
            # brake harder than asked, the brake is released and the row is solved as when driving.
            i_out, others, ratio, R_red, key_red = alloc.eliminate_brake(key, Rm, main_names)
            b_red = np.append(b[others] - ratio * b[i_out], cfg.regen_row_weight * b[i_out])
            Tvec, saturated = _box_lsq(alloc, key_red, R_red, b_red, T_base, u0, unknowns, bounds_lo, bounds_hi)
            row = Rm[i_out]
            t_out = (b[i_out] - (row @ Tvec - row[OUT] * Tvec[OUT])) / row[OUT]
            if t_out <= -t_road:
                Tvec[OUT] = t_out
                brake = float(t_out + t_road)
            else:
                _, Rm2, _, _, _, _, _ = alloc.rows(state, syncing, control_engine, want_mgs, critical, "drive",
                                                   fine_sync)
                key2 = (state.clutches, syncing, control_engine, want_mgs, critical, "drive", fine_sync)
                b2 = b.copy()
                b2[i_out] = t_pt
                Tvec, saturated = _box_lsq(alloc, key2, Rm2, b2, T_base, u0, unknowns, bounds_lo, bounds_hi)
        else:
            Tvec, saturated = _box_lsq(alloc, key, Rm, b, T_base, u0, unknowns, bounds_lo, bounds_hi)
        delivered = float(J_veh * (state.A_star[OUT] @ Tvec) - Tvec[OUT])
        T = Tvec.tolist()
        if stopped:
            brake = min(t_dem, 0.0)
        Tvec = np.array(T)
        shortfall = max(t_dem - delivered - brake, 0.0) if not stopped else 0.0
        # ---- integrate
        xi_new = xi + dt * (state.Phi @ Tvec)
        # end-of-step speeds of the smooth dynamics: the actuators' work over the step is counted at
        # these; the impulses below act at the end of the step and their energy is booked separately
        w_new = state.K @ xi_new
        hold = 0.0
        engine_hold = 0.0
        engine_stop_torque = 0.0
        w_out_new = float(w_new[OUT])
        if w_out_new < 0.0 or (stopped and w_out_new > 0.0):
            # the brakes hold the vehicle at rest: an impulse on the output node
            ke0 = state.kinetic_energy_j(xi_new)
            lam = -w_out_new / state.A_star[OUT, OUT]
            xi_new = xi_new + lam * state.Phi[:, OUT]
            hold = ke0 - state.kinetic_energy_j(xi_new)
        w_e_new = float(state.K[ENG] @ xi_new)
        if w_e_new < 0.0 and not state.locked[ENG] and state.A_star[ENG, ENG] > 1e-12:
            # an engine does not turn backwards (a one-way clutch, as in several dedicated hybrid
            # transmissions; also its friction and compression): an impulse on the engine node stops
            # it at zero -- jointly with the output hold when the car is held too
            ke0 = state.kinetic_energy_j(xi_new)
            held = [ENG] + ([OUT] if hold > 0.0 or (stopped and w_out_new > 0.0) else [])
            A = state.A_star[np.ix_(held, held)]
            # (least squares: with the engine tied to the output the two conditions are one)
            lam = np.linalg.lstsq(A, -(state.K[held] @ xi_new), rcond=1e-10)[0] if len(held) > 1 else \
                np.array([-w_e_new / state.A_star[ENG, ENG]])
            xi_new = xi_new + state.Phi[:, held] @ lam
            engine_hold = ke0 - state.kinetic_energy_j(xi_new)
            engine_stop_torque = abs(float(lam[0])) / dt
        # ---- controller states
        if control_engine and not saturated:
            eng_int += dt * e_w
        elif not control_engine:
            eng_int = 0.0
        f_ach = (delivered + brake) * fd / r if not stopped else f_cmd
        drv_int += dt * (ki_drv * err + (f_ach - f_cmd) / tt_drv)
        if standstill:
            drv_int = min(drv_int, 0.0)
        # ---- record
        R_["time_s"][k] = t
        R_["ref_speed_m_s"][k] = v_ref
        R_["speed_m_s"][k] = v
        R_["wheel_force_demand_n"][k] = f_cmd
        R_["output_torque_demand_nm"][k] = t_dem
        R_["output_torque_nm"][k] = delivered if not stopped else 0.0
        R_["brake_torque_nm"][k] = brake
        R_["shortfall_nm"][k] = shortfall
        R_["road_load_torque_nm"][k] = t_road
        R_["engine_on"][k] = fuelled
        R_["engine_speed_rad_s"][k] = w_e
        R_["engine_torque_nm"][k] = T[ENG]
        R_["mg1_speed_rad_s"][k] = w_1
        R_["mg1_torque_nm"][k] = T[MG1]
        R_["mg2_speed_rad_s"][k] = w_2
        R_["mg2_torque_nm"][k] = T[MG2]
        R_["output_speed_rad_s"][k] = w_out
        R_["state_code"][k] = code(state.label)
        R_["request_code"][k] = code(req_state.label)
        R_["synchronising"][k] = bool(syncing)
        R_["w_out_end"][k] = w_new[0]
        R_["w_e_end"][k] = w_new[1]
        R_["w_1_end"][k] = w_new[2]
        R_["w_2_end"][k] = w_new[3]
        R_["ext_torque_nm"][k] = T[OUT]
        R_["hold_loss_j"][k] = hold
        R_["engine_hold_loss_j"][k] = engine_hold
        R_["engine_stop_torque_nm"][k] = engine_stop_torque
        R_["soc_seen"][k] = soc_seen
        xi = xi_new
        if not np.all(np.isfinite(xi)) or abs(float(xi @ xi)) > 1e12:
            raise SimulationError(f"simulation diverged at t = {t:.2f} s in clutch state {state.label}")
        if (k + 1) % steps_per_chunk == 0:
            finish_chunk(k + 1)
            if progress is not None:
                progress((k + 1) / n_steps)
    finish_chunk(n_steps)
    return _finish(topology, cycle, policy, pt, cfg, gb, rec, batt_power, soc_trace, soc, state, xi, events,
                   state_codes, clutch_loss, wall0)


def _box_lsq(alloc, key, R, b, T, u0, unknowns, lo, hi):
    """Bounded weighted least squares ``min |R T - b|²`` over the unknown torques (exact).

    The unconstrained least-norm solution is tried first (the usual case);
    otherwise every assignment of the unknowns to free / lower / upper bound
    is solved (at most 3³ = 27 small solves) and the feasible one with the
    least residual kept, so saturation never flips an actuator to the wrong
    bound as a greedy clip can.
    """
    T = np.array(T, dtype=float)

    def solve(free, fixed):
        Tv = T.copy()
        for i, v in fixed.items():
            Tv[i] = v
        uidx, fidx, H, F, L = alloc.solver(key, R, tuple(free))
        if len(uidx):
            u0v = np.array([min(max(u0[i], lo[i]), hi[i]) for i in uidx])
            Tv[uidx] = u0v + L @ (b - F @ Tv[fidx] - H @ u0v)
        return Tv

    Tv = solve(unknowns, {})
    if all(lo[i] - 1e-9 <= Tv[i] <= hi[i] + 1e-9 for i in unknowns):
        return Tv, False
    # Fast path: fix the worst violator at its bound, re-solve, repeat; accept the result when it is
    # feasible and every fixed torque sits at the bound its gradient pushes it to (KKT).
    fixed: dict = {}
    free = list(unknowns)
    for _ in range(len(unknowns)):
        worst, excess = -1, 1e-9
        for i in free:
            e = max(lo[i] - Tv[i], Tv[i] - hi[i]) / (hi[i] - lo[i] + 1e-9)
            if e > excess:
                worst, excess = i, e
        if worst < 0:
            grad = R.T @ (R @ Tv - b)
            if all((grad[i] <= 1e-9) if v >= hi[i] else (grad[i] >= -1e-9) for i, v in fixed.items()):
                return Tv, True
            break
        fixed[worst] = lo[worst] if Tv[worst] < lo[worst] else hi[worst]
        free = [i for i in free if i != worst]
        Tv = solve(free, fixed)
    best = None
    for combo in product((0, 1, 2), repeat=len(unknowns)):
        if not any(combo):
            continue
        fixed = {i: (lo[i] if c == 1 else hi[i]) for i, c in zip(unknowns, combo) if c}
        free = [i for i, c in zip(unknowns, combo) if not c]
        Tv = solve(free, fixed)
        if any(Tv[i] < lo[i] - 1e-6 or Tv[i] > hi[i] + 1e-6 for i in free):
            continue
        res = R @ Tv - b
        obj = float(res @ res) + 1e-9 * sum((Tv[i] - u0[i]) ** 2 for i in unknowns)
        if best is None or obj < best[0] - 1e-12:
            best = (obj, Tv)
    return best[1], True


def _log_event(events, t, kind, old, new, detail, sync_t0):
    events.append({
        "time_s": t, "kind": kind, "from": old.label, "to": new.label, "detail": detail,
        "max_component_speed_jump_rad_s": 0.0, "max_node_speed_jump_rad_s": 0.0,
        "vehicle_speed_jump_kmh": 0.0, "energy_loss_j": 0.0, "sync_duration_s": float(t - sync_t0),
    })


def _mg_electrical(mg, speed, torque):
    """Electrical power [W]; torques are within limits by construction, speeds may leave the map."""
    p = mg.electrical_power_w(speed, torque)
    bad = ~np.isfinite(p)
    if np.any(bad):
        # outside the speed range (an idling MG overspeeding) or a hair over a limit: clip and evaluate
        ws = np.clip(speed, mg.min_speed_rad_s, mg.max_speed_rad_s)
        lim = np.nan_to_num(mg.max_torque_nm(ws))
        ts = np.clip(torque, -lim, lim)
        p2 = speed * torque + np.nan_to_num(mg.loss_w(ws, ts))
        p = np.where(bad, p2, p)
    return p


def _finish(topology, cycle, policy, pt, cfg, gb, rec, batt_power, soc_trace, soc_final, state, xi, events,
            state_codes, clutch_loss, wall0) -> SimResult:
    dt = cfg.dt_s
    labels = {v: k for k, v in state_codes.items()}
    frame = pd.DataFrame({
        "time_s": rec["time_s"],
        "ref_speed_m_s": rec["ref_speed_m_s"],
        "speed_m_s": rec["speed_m_s"],
        "speed_error_kmh": (rec["speed_m_s"] - rec["ref_speed_m_s"]) * KMH,
        "output_speed_rad_s": rec["output_speed_rad_s"],
        "wheel_force_demand_n": rec["wheel_force_demand_n"],
        "output_torque_demand_nm": rec["output_torque_demand_nm"],
        "output_torque_nm": rec["output_torque_nm"],
        "brake_torque_nm": rec["brake_torque_nm"],
        "shortfall_nm": rec["shortfall_nm"],
        "road_load_torque_nm": rec["road_load_torque_nm"],
        "clutch_state": [labels[int(c)] for c in rec["state_code"]],
        "requested_state": [labels[int(c)] for c in rec["request_code"]],
        "synchronising": rec["synchronising"].astype(bool),
        "engine_on": rec["engine_on"].astype(bool),
        "engine_speed_rad_s": rec["engine_speed_rad_s"],
        "engine_torque_nm": rec["engine_torque_nm"],
        "mg1_speed_rad_s": rec["mg1_speed_rad_s"],
        "mg1_torque_nm": rec["mg1_torque_nm"],
        "mg2_speed_rad_s": rec["mg2_speed_rad_s"],
        "mg2_torque_nm": rec["mg2_torque_nm"],
        "battery_power_w": batt_power,
        "soc": soc_trace,
    })
    types = {}
    for lab in state_codes:
        st = gb.state(() if lab == "none" else tuple(lab.split("+")))
        cls = classify_state(topology, st.clutches)
        types[(lab, True)] = cls.mode_type
        types[(lab, False)] = cls.engine_off_type or cls.mode_type
    frame["mode_type"] = [types[key] for key in zip(frame["clutch_state"], frame["engine_on"])]
    # Fuel at the speed the torque command was clipped at (start of step); the clip again with the
    # exact full-load curve removes the table's interpolation error (a hair above the curve is NaN).
    w_e = np.clip(rec["engine_speed_rad_s"], 0.0, pt.engine.max_speed_rad_s)
    on = rec["engine_on"] > 0
    t_e = np.clip(rec["engine_torque_nm"], 0.0, np.nan_to_num(pt.engine.max_torque_nm(w_e)))
    fuel = np.where(on, pt.engine.fuel_rate_g_s(w_e, np.where(on, t_e, 0.0)), 0.0)
    if not np.all(np.isfinite(fuel)):
        bad = int(np.flatnonzero(~np.isfinite(fuel))[0])
        raise SimulationError(f"engine operating point outside its map at t = {rec['time_s'][bad]:.2f} s "
                              f"({w_e[bad]:.1f} rad/s, {t_e[bad]:.1f} N m)")
    frame["fuel_rate_g_s"] = fuel
    engine_fuel = float(fuel.sum() * dt)
    equivalent = float(equivalent_fuel_g(pt.initial_soc, soc_final, pt.battery))

    # ---- energy balance (mid-step speeds: exact for the Euler step)
    mid = {}
    for name, start, end in (("out", "output_speed_rad_s", "w_out_end"), ("e", "engine_speed_rad_s", "w_e_end"),
                             ("1", "mg1_speed_rad_s", "w_1_end"), ("2", "mg2_speed_rad_s", "w_2_end")):
        mid[name] = 0.5 * (rec[start] + rec[end])
    w_engine = float(np.sum(rec["engine_torque_nm"] * mid["e"]) * dt)
    w_mg1 = float(np.sum(rec["mg1_torque_nm"] * mid["1"]) * dt)
    w_mg2 = float(np.sum(rec["mg2_torque_nm"] * mid["2"]) * dt)
    road = float(np.sum(rec["road_load_torque_nm"] * mid["out"]) * dt)
    brake_work = float(-np.sum(rec["brake_torque_nm"] * mid["out"]) * dt)
    hold = float(rec["hold_loss_j"].sum())
    engine_hold = float(rec["engine_hold_loss_j"].sum())
    gb0 = gb.state(state.clutches)
    ke_final = gb0.kinetic_energy_j(xi)
    e_batt = float(batt_power.sum() * dt)
    e_fuel = engine_fuel * 1e-3 * pt.engine.lower_heating_value_j_kg
    sources = w_engine + w_mg1 + w_mg2
    sinks = road + brake_work + hold + engine_hold + clutch_loss + ke_final
    gross = float(np.sum(np.abs(rec["engine_torque_nm"] * mid["e"]) + np.abs(rec["mg1_torque_nm"] * mid["1"])
                         + np.abs(rec["mg2_torque_nm"] * mid["2"])) * dt)
    energy = {
        "fuel_j": e_fuel,
        "engine_work_j": w_engine,
        "battery_j": e_batt,
        "mg1_work_j": w_mg1,
        "mg2_work_j": w_mg2,
        "mg_losses_j": e_batt - w_mg1 - w_mg2,
        "road_load_j": road,
        "friction_brake_j": brake_work + hold,
        "clutch_loss_j": float(clutch_loss),
        "engine_stop_j": engine_hold,
        "kinetic_energy_final_j": ke_final,
        "residual_j": sources - sinks,
        "gross_actuator_work_j": gross,
        "closure": (sources - sinks) / gross if gross > 0 else 0.0,
    }
    ev = pd.DataFrame(events, columns=["time_s", "kind", "from", "to", "detail", "max_component_speed_jump_rad_s",
                                       "max_node_speed_jump_rad_s", "vehicle_speed_jump_kmh", "energy_loss_j",
                                       "sync_duration_s"])
    n_clutch = int(sum(len(e["detail"].split("+")) for e in events if e["detail"] and e["kind"] != "abort"))
    tracking = speed_tracking(frame)
    dem = frame["output_torque_demand_nm"].to_numpy()
    achieved = frame["output_torque_nm"].to_numpy() + frame["brake_torque_nm"].to_numpy()
    moving = (frame["ref_speed_m_s"].to_numpy() > 0) | (frame["speed_m_s"].to_numpy() > 0.05)
    torque_rms = float(np.sqrt(np.mean((achieved - dem)[moving] ** 2))) if moving.any() else 0.0
    vs_policy = _torque_vs_policy(frame, policy)
    pos = np.clip(dem, 0, None) * frame["output_speed_rad_s"].to_numpy()
    missed = np.clip(dem - achieved, 0, None) * frame["output_speed_rad_s"].to_numpy()
    summary = {
        "topology": topology.name,
        "cycle": getattr(cycle, "name", "cycle"),
        "policy": policy.kind,
        "dt_s": dt,
        **{k: round(v, 6) if isinstance(v, float) else v for k, v in tracking.items()},
        "torque_tracking_rms_nm": torque_rms,
        "torque_vs_policy_rms_nm": vs_policy,
        "engine_fuel_g": engine_fuel,
        "equivalent_fuel_g": equivalent,
        "total_fuel_g": engine_fuel + equivalent,
        "soc_final": soc_final,
        "clutch_events": n_clutch,
        "aborted_synchronisations": int(sum(1 for e in events if e["kind"] == "abort")),
        "mode_changes": int(np.count_nonzero(
            (frame["clutch_state"].to_numpy()[1:] != frame["clutch_state"].to_numpy()[:-1])
            | (frame["engine_on"].to_numpy()[1:] != frame["engine_on"].to_numpy()[:-1]))),
        "engine_starts": int(np.count_nonzero(frame["engine_on"].to_numpy()[1:] & ~frame["engine_on"].to_numpy()[:-1])),
        "max_clutch_speed_jump_rad_s": float(ev["max_component_speed_jump_rad_s"].max()) if len(ev) else 0.0,
        "max_vehicle_speed_jump_kmh": float(ev["vehicle_speed_jump_kmh"].max()) if len(ev) else 0.0,
        "engine_stop_j": engine_hold,
        "engine_stop_max_torque_nm": float(rec["engine_stop_torque_nm"].max()),
        "wheel_energy_demanded_kj": float(pos.sum() * dt / 1e3),
        "wheel_energy_missed_kj": float(missed.sum() * dt / 1e3),
        "energy_balance_closure": energy["closure"],
        "runtime_s": _time.perf_counter() - wall0,
    }
    return SimResult(frame=frame, summary=summary, events=ev, energy=energy)


def _torque_vs_policy(frame: pd.DataFrame, policy: Policy) -> float:
    """RMS difference [N m] between the simulated output torque and the policy's, on the policy's time base."""
    pf = policy.frame
    if "output_torque_nm" not in pf:
        return float("nan")
    t = frame["time_s"].to_numpy()
    k = np.clip(((t - pf["time_s"].iloc[0]) / policy._dt).astype(int), 0, len(pf) - 1)
    ref = pf["output_torque_nm"].to_numpy(dtype=float)[k]
    if "brake_torque_nm" in pf:
        ref = ref + np.nan_to_num(pf["brake_torque_nm"].to_numpy(dtype=float)[k])
    sim = frame["output_torque_nm"].to_numpy() + frame["brake_torque_nm"].to_numpy()
    ok = np.isfinite(ref)
    return float(np.sqrt(np.mean((sim[ok] - ref[ok]) ** 2))) if ok.any() else float("nan")


# ---------------------------------------------------------------------------
# Convenience: policy from the DP, the five presets beside Table 4.1
# ---------------------------------------------------------------------------

#: The thesis's five presets, in the order of its tables.
#: Fixed cost per change of operating mode given to the DP whose result the
#: simulation executes [g]: without it the optimum switches mode almost every
#: second (tens of clutch shifts and engine starts over US06), which no clutch
#: synchronisation (~1-2 s) or engine start (~1 s) can follow; with it the DP's
#: fuel changes by ~0.5% (docs/simulation.md §4).
DEFAULT_DP_SHIFT_COST_G = 1.0


def policy_frame(topology, cycle, policy="dp", powertrain=None, dp_shift_cost_g: float = DEFAULT_DP_SHIFT_COST_G,
                 dp_options: dict | None = None):
    """The policy frame to simulate, and the DP result when it comes from the DP.

    Parameters
    ----------
    topology, cycle
        As :func:`simulate`.
    policy : {"dp", "rule"}, path, or DataFrame
        ``"dp"``: run :func:`hevpg_modes.dp.run_dp` (charge-sustaining, with
        ``dp_shift_cost_g``); ``"rule"``: :func:`hevpg_modes.policy.rule_policy_frame`;
        a path: a CSV written by ``hevpg dp --out``; a DataFrame: used as is.
    dp_options : dict, optional
        More keyword arguments of ``run_dp``.

    Returns
    -------
    (pandas.DataFrame, DPResult or None)
    """
    from .policy import load_policy_frame, rule_policy_frame

    if isinstance(policy, pd.DataFrame):
        return policy, None
    if isinstance(policy, str) and policy == "dp":
        from .dp import run_dp

        options = {"shift_cost_g": dp_shift_cost_g, **(dp_options or {})}
        result = run_dp(topology, cycle, powertrain, **options)
        return result.frame, result
    if isinstance(policy, str) and policy == "rule":
        return rule_policy_frame(topology, cycle, powertrain), None
    return load_policy_frame(policy), None


def run_simulation(topology, cycle="us06", policy="dp", supervisor: str = "table", powertrain=None,
                   config: SimConfig | None = None, dp_shift_cost_g: float = DEFAULT_DP_SHIFT_COST_G,
                   progress=None):
    """Load what is named, build the policy, simulate; return ``(SimResult, DPResult or None)``.

    ``topology`` and ``cycle`` may be names (presets, bundled cycles) or
    objects; ``supervisor`` is ``"table"`` (the thesis's time-indexed table)
    or ``"feedback"`` (state-feedback map), see :mod:`hevpg_modes.policy`.
    """
    from .components.params import load_powertrain
    from .cycles import load_cycle
    from .policy import make_policy
    from .topology import load_topology

    if not isinstance(topology, Topology):
        topology = load_topology(topology)
    if isinstance(cycle, str):
        cycle = load_cycle(cycle)
    powertrain = powertrain or load_powertrain()
    frame, dp_result = policy_frame(topology, cycle, policy, powertrain, dp_shift_cost_g)
    pol = make_policy(frame, topology, supervisor)
    result = simulate(topology, cycle, pol, powertrain, config, progress=progress)
    if dp_result is not None:
        result.summary["dp_total_fuel_g"] = float(dp_result.totals["total_fuel_g"])
        result.summary["dp_soc_final"] = float(dp_result.totals["soc_final"])
        result.summary["fuel_vs_dp_percent"] = 100.0 * (
            result.summary["total_fuel_g"] / dp_result.totals["total_fuel_g"] - 1.0)
    return result, dp_result


def simulate_all(cycle="us06", topologies: Sequence[str] | None = None, supervisor: str = "table",
                 powertrain=None, config: SimConfig | None = None,
                 dp_shift_cost_g: float = DEFAULT_DP_SHIFT_COST_G, log=None) -> tuple[pd.DataFrame, dict]:
    """Simulate the presets under their DP policies; one row each beside the DP and Table 4.1.

    Returns
    -------
    (pandas.DataFrame, dict)
        The table, and ``{topology: SimResult}``.  Presets that are not
        installed are skipped (and logged).
    """
    from .topology import preset_names

    names = list(topologies) if topologies else [p for p in THESIS_PRESETS if p in preset_names()]
    missing = [p for p in THESIS_PRESETS if topologies is None and p not in preset_names()]
    if missing and log:
        log(f"presets not installed, skipped: {missing}")
    thesis = thesis_table_4_1()
    rows, results = [], {}
    for name in names:
        if log:
            log(f"simulate: {name} ...")
        res, dp = run_simulation(name, cycle, "dp", supervisor, powertrain, config, dp_shift_cost_g)
        s = res.summary
        results[name] = res
        row = {
            "topology": name,
            "speed_rms_kmh": s["speed_rms_kmh"],
            "speed_max_error_kmh": s["speed_max_error_kmh"],
            "speed_rms_followable_kmh": s["speed_rms_followable_kmh"],
            "shortfall_s": s["shortfall_s"],
            "torque_tracking_rms_nm": s["torque_tracking_rms_nm"],
            "engine_fuel_g": s["engine_fuel_g"],
            "equivalent_fuel_g": s["equivalent_fuel_g"],
            "total_fuel_g": s["total_fuel_g"],
            "dp_total_fuel_g": s["dp_total_fuel_g"],
            "fuel_vs_dp_percent": s["fuel_vs_dp_percent"],
            "soc_final": s["soc_final"],
            "dp_soc_final": s["dp_soc_final"],
            "clutch_events": s["clutch_events"],
            "dp_clutch_shifts": int(dp.totals.get("clutch_shifts", 0)),
            "runtime_s": s["runtime_s"],
        }
        if name in thesis.index:
            th = thesis.loc[name]
            row.update({
                "thesis_total_fuel_g": th["total_fuel"],
                "thesis_soc_final": th["final_soc"] / 100.0,
                "thesis_speed_rms_printed": th["speed_tracking_rms"],
                "thesis_torque_error_nm": th["torque_tracking_error"],
            })
        rows.append(row)
    return pd.DataFrame(rows), results


def format_all_table(table: pd.DataFrame) -> str:
    """Plain-text form of :func:`simulate_all`'s table."""
    cols = [("topology", "topology", "{}"), ("speed_rms_kmh", "RMS km/h", "{:.2f}"),
            ("speed_rms_followable_kmh", "RMS foll.", "{:.2f}"), ("speed_max_error_kmh", "max km/h", "{:.1f}"),
            ("shortfall_s", "short s", "{:.1f}"), ("total_fuel_g", "sim g", "{:.1f}"),
            ("dp_total_fuel_g", "DP g", "{:.1f}"), ("fuel_vs_dp_percent", "sim-DP %", "{:+.1f}"),
            ("soc_final", "SoC", "{:.3f}"), ("dp_soc_final", "DP SoC", "{:.3f}"),
            ("clutch_events", "clutch", "{}"), ("thesis_total_fuel_g", "T4.1 g", "{:.1f}"),
            ("thesis_soc_final", "T4.1 SoC", "{:.3f}"), ("thesis_speed_rms_printed", "T4.1 RMS*", "{:.2f}")]
    cols = [c for c in cols if c[0] in table.columns]
    head = [h for _, h, _ in cols]
    body = [[(fmt.format(r[k]) if r[k] == r[k] else "-") for k, _, fmt in cols] for _, r in table.iterrows()]
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(head)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(head, widths))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(b, widths)) for b in body]
    lines.append("sim g / DP g: engine + equivalent fuel of the net SoC change (thesis accounting); "
                 "T4.1: thesis Table 4.1 (*RMS as printed, 'm/s').")
    return "\n".join(lines)
