"""Per-step candidate controls of every operating mode, and their Pareto reduction.

For each time step of a drive cycle and each *operating mode* (a useful
clutch state driven with the engine fuelled, or the same state with the
engine unfuelled), this module grids the mode's free controls (free speeds,
then free torques, from :class:`~hevpg_modes.classify.ControlRelations`),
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
  (:attr:`~hevpg_modes.cycles.DriveCycle.step_mean_speed_m_s`,
  :attr:`~hevpg_modes.cycles.DriveCycle.step_acceleration_m_s2`), so the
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

import warnings
from dataclasses import dataclass, field
from itertools import combinations, product
from typing import Sequence

import numpy as np

from .classify import ControlRelations, StateClass, classify_topology
from .constants import ENG, MG1, MG2, OUT
from .errors import GridError, HevpgError
from .topology import COMPONENTS, Topology

__all__ = [
    "ControlGrid",
    "GRIDS",
    "OperatingMode",
    "operating_modes",
    "StepDemand",
    "step_demand",
    "StepInfo",
    "ModeCandidates",
    "CandidateSet",
    "generate_candidates",
    "evaluate_mode",
    "pareto_mask",
    "CANDIDATE_FIELDS",
]

_ACT = (ENG, MG1, MG2)
#: Numerical slack on torque limits [N m]: grid points placed on a limit by
#: one expression and checked by another must not be lost to rounding.
_TORQUE_TOL = 1e-7
#: Per-candidate quantities stored for every (step, mode) [units in the names].
CANDIDATE_FIELDS = (
    "fuel_rate_g_s",
    "battery_power_w",
    "output_torque_nm",
    "engine_speed_rad_s",
    "engine_torque_nm",
    "mg1_speed_rad_s",
    "mg1_torque_nm",
    "mg2_speed_rad_s",
    "mg2_torque_nm",
    "mg1_power_w",
    "mg2_power_w",
)


# --------------------------------------------------------------------- grids
@dataclass(frozen=True)
class ControlGrid:
    """Resolution of the control and SoC grids of the DP.

    Each free control is gridded over its feasible interval at that step
    (computed exactly from the limits), so the end points -- full load,
    torque limits, 75 rad/s -- are always grid points.

    Attributes
    ----------
    name : str
    n_speed : int
        Points over a free speed's feasible interval (engine speed in split
        and series modes: 75..500 rad/s or narrower).
    n_torque : int
        Points over the feasible interval of a single free torque.
    n_torque_2d : int
        Points per axis when a mode has two free torques.
    n_brake : int
        Output-torque levels in braking for engine-off modes, from maximum
        regeneration to zero (friction brakes take the rest).
    n_brake_engine : int
        The same for engine-on modes (fuel burnt while braking is rarely
        useful; 2 levels: maximum regeneration and zero).
    soc_step : float [-]
        SoC grid spacing (1e-4 of a 27 kWh pack is 9.7 kJ).
    soc_band : float or None [-]
        Half-width of the SoC band around the Lagrangian trajectory that the
        DP grid covers (widened automatically when the solution touches it);
        None: the whole SoC window.
    max_soc_rows : int
        Cap on SoC grid points per step; a wider band coarsens ``soc_step``.
    """

    name: str
    n_speed: int
    n_torque: int
    n_torque_2d: int
    n_brake: int
    n_brake_engine: int
    soc_step: float
    soc_band: float | None = 0.02
    max_soc_rows: int = 2400

    def refined(self, name: str | None = None) -> "ControlGrid":
        """The grid with every spacing halved (``n -> 2n - 1`` points, half the SoC step)."""
        return ControlGrid(
            name or f"{self.name}/2",
            2 * self.n_speed - 1,
            2 * self.n_torque - 1,
            2 * self.n_torque_2d - 1,
            2 * self.n_brake - 1,
            max(2 * self.n_brake_engine - 1, 2),
            self.soc_step / 2.0,
            self.soc_band,
            2 * self.max_soc_rows,
        )

    def to_dict(self) -> dict:
        return dict(self.__dict__)


#: Named grids; ``fine`` halves every spacing of ``default``.
GRIDS: dict[str, ControlGrid] = {
    "coarse": ControlGrid("coarse", 11, 11, 7, 5, 2, 4e-4, 0.04),
    "default": ControlGrid("default", 21, 21, 11, 9, 2, 1e-4, 0.02),
}
GRIDS["fine"] = GRIDS["default"].refined("fine")




def resolve_grid(grid: str | ControlGrid) -> ControlGrid:
    """A :class:`ControlGrid` from a name (``coarse``, ``default``, ``fine``) or itself."""
    if isinstance(grid, ControlGrid):
        return grid
    if grid not in GRIDS:
        raise GridError(f"unknown grid {grid!r}; valid grids: {', '.join(GRIDS)}")
    return GRIDS[grid]


# ------------------------------------------------------------ operating modes
@dataclass(frozen=True)
class OperatingMode:
    """A clutch state driven one way: engine fuelled or not.

    Attributes
    ----------
    index : int
        Position in the topology's list of operating modes.
    clutch_state : str
        Label of the clutch state, e.g. ``"CL1+CL3"`` or ``"none"``.
    engine_on : bool
        The engine is fuelled (it then runs at >= ``min_speed_on_rad_s``).
    mode_type : int or None
        Mode type (1-14) this operating mode amounts to.
    mode_name : str
    relations : ControlRelations
    """

    index: int
    clutch_state: str
    engine_on: bool
    mode_type: int | None
    mode_name: str
    relations: ControlRelations = field(repr=False)

    @property
    def label(self) -> str:
        """``"CL1 (engine on)"``."""
        return f"{self.clutch_state} (engine {'on' if self.engine_on else 'off'})"

    @property
    def n_free_speeds(self) -> int:
        return len(self.relations.free_speeds)

    @property
    def n_free_torques(self) -> int:
        return len(self.relations.free_torques)


def operating_modes(topology_or_states) -> list[OperatingMode]:
    """Every (useful clutch state, engine on/off) pair that can drive the output.

    Parameters
    ----------
    topology_or_states : Topology or sequence of StateClass
        A topology (classified here) or its useful states.

    Returns
    -------
    list of OperatingMode
        In the order of the useful states, engine-on before engine-off.
        Modes with more than two free speeds or free torques are left out
        with a warning (none of the thesis layouts has them).
    """
    from .classify import MODE_TYPE_NAMES

    if isinstance(topology_or_states, Topology):
        states = classify_topology(topology_or_states).useful()
    else:
        states = list(topology_or_states)
    modes: list[OperatingMode] = []
    for s in states:
        pairs = []
        if s.controls is not None:
            on = bool(s.controls.active[ENG])
            pairs.append((on, s.mode_type, s.controls))
        if s.engine_off_controls is not None:
            pairs.append((False, s.engine_off_type, s.engine_off_controls))
        for on, mtype, rel in pairs:
            if len(rel.free_speeds) > 2 or len(rel.free_torques) > 2:
                warnings.warn(
                    f"operating mode {s.label} (engine {'on' if on else 'off'}) has "
                    f"{len(rel.free_speeds)} free speeds and {len(rel.free_torques)} free torques; "
                    "the DP grids at most 2 of each, so it is left out",
                    stacklevel=2,
                )
                continue
            name = MODE_TYPE_NAMES.get(mtype, "unclassified") if mtype else "unclassified"
            modes.append(OperatingMode(len(modes), s.label, on, mtype, name, rel))
    return modes


# ------------------------------------------------------------------- demand
@dataclass(frozen=True)
class StepDemand:
    """What the cycle asks of the gearbox output at each step ``k -> k+1``.

    Attributes
    ----------
    time_s : array [s]
        Start time of each step.
    dt_s : float [s]
    speed_m_s : array [m/s]
        Step mean speed.
    acceleration_m_s2 : array [m/s^2]
    grade_rad : array [rad]
    output_speed_rad_s : array [rad/s]
        Gearbox output shaft (before the final drive).
    output_torque_demand_nm : array [N m]
        Torque the gearbox output must deliver (negative: braking).
    wheel_power_w : array [W]
        Tractive power at the wheels (negative when braking).
    """

    time_s: np.ndarray
    dt_s: float
    speed_m_s: np.ndarray
    acceleration_m_s2: np.ndarray
    grade_rad: np.ndarray
    output_speed_rad_s: np.ndarray
    output_torque_demand_nm: np.ndarray
    wheel_power_w: np.ndarray

    @property
    def n_steps(self) -> int:
        return self.time_s.size


def step_demand(cycle, powertrain) -> StepDemand:
    """Per-step output-shaft speed and torque demand of a cycle (mean-speed convention)."""
    vehicle = powertrain.vehicle
    v = np.asarray(cycle.step_mean_speed_m_s, dtype=float)
    a = np.asarray(cycle.step_acceleration_m_s2, dtype=float)
    grade = np.asarray(cycle.step_grade_rad, dtype=float)
    force = vehicle.road_load_force_n(v, a, grade)
    return StepDemand(
        time_s=np.asarray(cycle.time_s[:-1], dtype=float),
        dt_s=float(cycle.dt_s),
        speed_m_s=v,
        acceleration_m_s2=a,
        grade_rad=grade,
        output_speed_rad_s=np.asarray(vehicle.output_shaft_speed_rad_s(v), dtype=float),
        output_torque_demand_nm=np.asarray(vehicle.output_shaft_torque_nm(force), dtype=float),
        wheel_power_w=np.asarray(force * v, dtype=float),
    )


# ----------------------------------------------------------- small LP helper
def _lp_extrema(G: np.ndarray, lo: np.ndarray, hi: np.ndarray, j: int):
    """Min and max of ``x[j]`` over ``{x : lo <= G x <= hi}`` by vertex enumeration.

    Parameters
    ----------
    G : array (n_c, d)
        Constraint rows, full column rank, d <= 3.
    lo, hi : arrays (..., n_c)
        Bounds (NaN marks an unusable constraint: the point is infeasible).

    Returns
    -------
    xmin, xmax : arrays (...)
        NaN where the polytope is empty.  The polytope is bounded because
        ``G`` has full column rank and the bounds are finite, so the extrema
        are attained at vertices.
    """
    n_c, d = G.shape
    shape = lo.shape[:-1]
    xmin = np.full(shape, np.inf)
    xmax = np.full(shape, -np.inf)
    scale = 1.0 + np.maximum(np.abs(np.nan_to_num(lo)), np.abs(np.nan_to_num(hi)))
    tol = 1e-9 * scale
    for rows in combinations(range(n_c), d):
        Gs = G[list(rows)]
        if abs(np.linalg.det(Gs)) < 1e-12:
            continue
        inv = np.linalg.inv(Gs)
        for sides in product((0, 1), repeat=d):
            b = np.stack([(lo if s == 0 else hi)[..., r] for r, s in zip(rows, sides)], axis=-1)
            x = b @ inv.T
            Gx = x @ G.T
            with np.errstate(invalid="ignore"):
                ok = np.all((Gx >= lo - tol) & (Gx <= hi + tol), axis=-1)
            xj = x[..., j]
            xmin = np.where(ok & (xj < xmin), xj, xmin)
            xmax = np.where(ok & (xj > xmax), xj, xmax)
    empty = ~np.isfinite(xmin)
    xmin[empty] = np.nan
    xmax[empty] = np.nan
    return xmin, xmax


# -------------------------------------------------------- mode evaluation
def _speed_bounds(powertrain, mode: OperatingMode):
    """Lower/upper speed limits per component row [rad/s] (output unbounded)."""
    eng, mg1, mg2 = powertrain.engine, powertrain.mg1, powertrain.mg2
    engine_lo = eng.min_speed_on_rad_s if mode.engine_on else 0.0
    lo = np.array([-np.inf, engine_lo, mg1.min_speed_rad_s, mg2.min_speed_rad_s])
    hi = np.array([np.inf, eng.max_speed_rad_s, mg1.max_speed_rad_s, mg2.max_speed_rad_s])
    return lo, hi


def _speeds(mode: OperatingMode, powertrain, w_out: np.ndarray, n_speed: int):
    """Component speeds over the free-speed grid.

    Returns
    -------
    speeds : array (4, P, n_s) [rad/s]
        NaN rows for idle components whose speed is not fixed.
    ok : array (P, n_s) of bool
        All determined speeds within limits.
    """
    S = mode.relations.speed_matrix
    ns = S.shape[1] - 1
    lo, hi = _speed_bounds(powertrain, mode)
    P = w_out.size
    finite_rows = [i for i in range(4) if np.all(np.isfinite(S[i]))]
    if ns == 0:
        u = w_out[:, None, None] * np.array([1.0])  # (P, 1, 1)
        free = np.zeros((P, 1, 0))
    elif ns == 1:
        # Exact feasible interval of the free speed from every speed limit.
        f_lo = np.full(P, -np.inf)
        f_hi = np.full(P, np.inf)
        for i in finite_rows:
            a, b = S[i, 0], S[i, 1]
            if i == OUT:
                continue
            if b == 0.0:
                inside = (a * w_out >= lo[i] - 1e-9) & (a * w_out <= hi[i] + 1e-9)
                f_lo = np.where(inside, f_lo, np.inf)
                continue
            l1 = (lo[i] - a * w_out) / b
            h1 = (hi[i] - a * w_out) / b
            if b < 0:
                l1, h1 = h1, l1
            f_lo = np.maximum(f_lo, l1)
            f_hi = np.minimum(f_hi, h1)
        empty = ~(f_lo <= f_hi) | ~np.isfinite(f_lo) | ~np.isfinite(f_hi)
        f_lo = np.where(empty, 0.0, f_lo)
        f_hi = np.where(empty, 0.0, f_hi)
        frac = np.linspace(0.0, 1.0, n_speed)
        free = (f_lo[:, None] + (f_hi - f_lo)[:, None] * frac[None, :])[:, :, None]  # (P, n, 1)
        free_ok = ~empty[:, None] & np.ones((1, n_speed), dtype=bool)
    else:
        # Two free speeds (dof 3): product grid over each component's own range.
        axes = []
        for comp in mode.relations.free_speeds:
            i = COMPONENTS.index(comp)
            axes.append(np.linspace(lo[i], hi[i], n_speed))
        g1, g2 = np.meshgrid(*axes, indexing="ij")
        free = np.broadcast_to(np.stack([g1.ravel(), g2.ravel()], -1)[None], (P, n_speed * n_speed, 2))
    n_s = free.shape[1]
    speeds = np.empty((4, P, n_s))
    for i in range(4):
        speeds[i] = S[i, 0] * w_out[:, None]
        for j in range(ns):
            speeds[i] += S[i, 1 + j] * free[:, :, j]
    ok = np.ones((P, n_s), dtype=bool) if ns != 1 else free_ok.copy()
    for i in finite_rows:
        if i == OUT:
            continue
        ok &= (speeds[i] >= lo[i] - 1e-9) & (speeds[i] <= hi[i] + 1e-9)
    return speeds, ok


def _torque_bounds(mode: OperatingMode, powertrain, speeds: np.ndarray):
    """Torque limits of the torque-carrying actuators at the given speeds.

    Returns
    -------
    rows : list of int
        Actuator rows (of COMPONENTS) with a nonzero torque row.
    lo, hi : arrays (..., len(rows)) [N m]
        NaN where the speed is outside the machine's range.
    """
    R = mode.relations.torque_matrix
    rows = [i for i in _ACT if np.any(R[i] != 0.0)]
    los, his = [], []
    for i in rows:
        if i == ENG:
            tmax = powertrain.engine.max_torque_nm(speeds[ENG])
            los.append(np.where(np.isnan(tmax), np.nan, 0.0))
            his.append(tmax)
        else:
            motor = powertrain.mg1 if i == MG1 else powertrain.mg2
            tmax = motor.max_torque_nm(speeds[i])
            los.append(-tmax)
            his.append(tmax)
    if not rows:
        shape = speeds.shape[1:]
        return rows, np.zeros(shape + (0,)), np.zeros(shape + (0,))
    return rows, np.stack(los, -1), np.stack(his, -1)


def output_torque_range(mode: OperatingMode, powertrain, speeds: np.ndarray):
    """Smallest and largest output torque of a mode at given speeds [N m].

    An exact LP over ``(T_out, free torques)`` with the actuators' torque
    limits (torque and mechanical power); battery limits are not included.

    Parameters
    ----------
    speeds : array (4, ...)

    Returns
    -------
    t_min, t_max : arrays (...)
        NaN where no torque at all is feasible.
    """
    R = mode.relations.torque_matrix
    rows, lo, hi = _torque_bounds(mode, powertrain, speeds)
    if not rows:
        nan = np.full(speeds.shape[1:], np.nan)
        return nan, nan
    G = R[rows]  # (n_c, 1 + m)
    return _lp_extrema(G, lo, hi, 0)


def evaluate_mode(
    mode: OperatingMode,
    powertrain,
    w_out: np.ndarray,
    t_out: np.ndarray,
    grid: ControlGrid,
    brake_frac: np.ndarray | None = None,
) -> dict:
    """Every grid candidate of one operating mode for a batch of rows.

    Parameters
    ----------
    mode : OperatingMode
    powertrain : Powertrain
    w_out : array (P,) [rad/s]
        Output speed of each row.
    t_out : array (P,) [N m]
        Traction rows: output torque to deliver.  Braking rows: the demand
        (negative); the delivered torque is ``brake_frac * max(demand,
        largest regeneration of the mode at those speeds)``.
    grid : ControlGrid
    brake_frac : array (P,), optional
        Fraction of the admissible regeneration, in [0, 1], for braking rows.

    Returns
    -------
    dict
        Arrays (P, n_points) for every name in :data:`CANDIDATE_FIELDS`,
        plus ``feasible`` (bool).  Infeasible points have ``fuel_rate_g_s =
        inf``.
    """
    rel = mode.relations
    R = rel.torque_matrix
    m = R.shape[1] - 1
    P = w_out.size
    speeds, ok = _speeds(mode, powertrain, w_out, grid.n_speed)  # (4, P, n_s)
    n_s = speeds.shape[2]
    rows, lo, hi = _torque_bounds(mode, powertrain, speeds)  # (P, n_s, n_c)
    with np.errstate(invalid="ignore"):
        ok &= np.all(np.isfinite(lo) & np.isfinite(hi), axis=-1) if rows else ok
    if brake_frac is not None:
        t_min, _ = output_torque_range(mode, powertrain, speeds)  # (P, n_s)
        target = np.maximum(t_out[:, None], t_min)
        ok &= np.isfinite(target) & (target <= 0.0)
        tout = brake_frac[:, None] * np.minimum(np.nan_to_num(target), 0.0)
    else:
        tout = np.broadcast_to(t_out[:, None], (P, n_s)).copy()
    G = R[rows] if rows else np.zeros((0, 1 + m))
    # Bounds on the free torques with T_out fixed: lo - g0 T <= G[:,1:] tau <= hi - g0 T.
    if rows:
        shift = G[:, 0][None, None, :] * tout[:, :, None]
        blo, bhi = lo - shift, hi - shift
    if m == 0:
        tau = np.zeros((P, n_s, 1, 0))
        t_ok = np.ones((P, n_s, 1), dtype=bool)
        if rows:
            with np.errstate(invalid="ignore"):
                t_ok &= (np.all((blo <= _TORQUE_TOL) & (bhi >= -_TORQUE_TOL), axis=-1))[:, :, None]
    elif m == 1:
        g = G[:, 1]
        f_lo = np.full((P, n_s), -np.inf)
        f_hi = np.full((P, n_s), np.inf)
        extra_ok = np.ones((P, n_s), dtype=bool)
        with np.errstate(invalid="ignore", divide="ignore"):
            for c in range(len(rows)):
                if g[c] == 0.0:
                    extra_ok &= (blo[..., c] <= _TORQUE_TOL) & (bhi[..., c] >= -_TORQUE_TOL)
                    continue
                l1, h1 = blo[..., c] / g[c], bhi[..., c] / g[c]
                if g[c] < 0:
                    l1, h1 = h1, l1
                f_lo = np.maximum(f_lo, l1)
                f_hi = np.minimum(f_hi, h1)
        good = extra_ok & (f_lo <= f_hi + 1e-9) & np.isfinite(f_lo) & np.isfinite(f_hi)
        f_hi = np.where(good, np.maximum(f_hi, f_lo), 0.0)
        f_lo = np.where(good, f_lo, 0.0)
        frac = np.linspace(0.0, 1.0, grid.n_torque)
        tau = (f_lo[..., None] + (f_hi - f_lo)[..., None] * frac)[..., None]  # (P, n_s, n_t, 1)
        t_ok = np.broadcast_to(good[..., None], tau.shape[:-1]).copy()
    else:
        # Two free torques: project the feasible polygon on the first, then
        # grid the second over its interval at each value of the first.
        G2 = G[:, 1:]
        with np.errstate(invalid="ignore"):
            t1_lo, t1_hi = _lp_extrema(G2, blo, bhi, 0)
        good1 = np.isfinite(t1_lo)
        t1_lo = np.where(good1, t1_lo, 0.0)
        t1_hi = np.where(good1, t1_hi, 0.0)
        n2 = grid.n_torque_2d
        frac = np.linspace(0.0, 1.0, n2)
        tau1 = t1_lo[..., None] + (t1_hi - t1_lo)[..., None] * frac  # (P, n_s, n1)
        f_lo = np.full(tau1.shape, -np.inf)
        f_hi = np.full(tau1.shape, np.inf)
        extra_ok = np.ones(tau1.shape, dtype=bool)
        with np.errstate(invalid="ignore", divide="ignore"):
            for c in range(len(rows)):
                rl = blo[..., c][..., None] - G2[c, 0] * tau1
                rh = bhi[..., c][..., None] - G2[c, 0] * tau1
                if G2[c, 1] == 0.0:
                    extra_ok &= (rl <= _TORQUE_TOL) & (rh >= -_TORQUE_TOL)
                    continue
                l1, h1 = rl / G2[c, 1], rh / G2[c, 1]
                if G2[c, 1] < 0:
                    l1, h1 = h1, l1
                f_lo = np.maximum(f_lo, l1)
                f_hi = np.minimum(f_hi, h1)
        good = good1[..., None] & extra_ok & (f_lo <= f_hi + 1e-9) & np.isfinite(f_lo) & np.isfinite(f_hi)
        f_hi = np.where(good, np.maximum(f_hi, f_lo), 0.0)
        f_lo = np.where(good, f_lo, 0.0)
        tau2 = f_lo[..., None] + (f_hi - f_lo)[..., None] * frac  # (P, n_s, n1, n2)
        tau = np.stack([np.broadcast_to(tau1[..., None], tau2.shape), tau2], -1)
        tau = tau.reshape(P, n_s, n2 * n2, 2)
        t_ok = np.broadcast_to(good[..., None], tau2.shape).reshape(P, n_s, n2 * n2).copy()
    n_t = tau.shape[2]
    feasible = ok[:, :, None] & t_ok  # (P, n_s, n_t)
    torques = np.empty((4, P, n_s, n_t))
    for i in range(4):
        torques[i] = R[i, 0] * tout[:, :, None]
        for j in range(m):
            torques[i] += R[i, 1 + j] * tau[..., j]
    # Final limit check (catches rounding) and clip onto the limits.
    for c, i in enumerate(rows):
        lo_c = lo[..., c][:, :, None]
        hi_c = hi[..., c][:, :, None]
        with np.errstate(invalid="ignore"):
            feasible &= (torques[i] >= lo_c - 1e-6) & (torques[i] <= hi_c + 1e-6)
        torques[i] = np.clip(torques[i], np.nan_to_num(lo_c), np.nan_to_num(hi_c))
    sp = np.broadcast_to(speeds[:, :, :, None], (4, P, n_s, n_t))
    flat = lambda a: a.reshape(P, n_s * n_t)  # noqa: E731
    feasible = flat(feasible)
    w = [flat(sp[i]) for i in range(4)]
    t = [flat(torques[i]) for i in range(4)]
    for i in range(4):
        # Idle components whose speed the kinematics leave open carry no torque.
        w[i] = np.where(np.isnan(w[i]), np.nan, w[i])
    eng = powertrain.engine
    with np.errstate(invalid="ignore"):
        if mode.engine_on:
            fuel = eng.fuel_rate_g_s(np.where(feasible, w[ENG], 0.0), np.where(feasible, t[ENG], 0.0))
        else:
            fuel = np.zeros_like(feasible, dtype=float)
        pw = []
        for i, motor in ((MG1, powertrain.mg1), (MG2, powertrain.mg2)):
            speed = w[i]
            known = np.isfinite(speed)
            p = motor.electrical_power_w(np.where(known & feasible, speed, 0.0), np.where(feasible, t[i], 0.0))
            p = np.where(known, p, 0.0)  # a free-spinning idle machine of unknown speed: no loss booked
            pw.append(p)
        p_batt = pw[0] + pw[1]
        feasible &= np.isfinite(fuel) & np.isfinite(p_batt)
        feasible &= powertrain.battery.within_power_limits(np.where(feasible, p_batt, 0.0))
    t_out_flat = flat(np.broadcast_to(tout[:, :, None], (P, n_s, n_t)))
    out = {
        "fuel_rate_g_s": np.where(feasible, fuel, np.inf),
        "battery_power_w": np.where(feasible, p_batt, np.inf),
        "output_torque_nm": t_out_flat,
        "engine_speed_rad_s": w[ENG],
        "engine_torque_nm": t[ENG],
        "mg1_speed_rad_s": w[MG1],
        "mg1_torque_nm": t[MG1],
        "mg2_speed_rad_s": w[MG2],
        "mg2_torque_nm": t[MG2],
        "mg1_power_w": pw[0],
        "mg2_power_w": pw[1],
        "feasible": feasible,
    }
    return out


# ------------------------------------------------------------------ Pareto
def pareto_mask(fuel: np.ndarray, power: np.ndarray, both: bool = False) -> np.ndarray:
    """Rows-wise Pareto front of (fuel rate, battery power), both minimised.

    Parameters
    ----------
    fuel, power : arrays (n_rows, n_points)
        Infeasible points carry ``fuel = inf``.
    both : bool
        Also keep the front of (fuel, -power) (points not beaten by one with
        less fuel *and* more battery power), needed when the cost-to-go may
        increase with SoC (the ``thesis`` objective penalises SoC above SoC_0).

    Returns
    -------
    array of bool (n_rows, n_points)
        One point per distinct non-dominated (fuel, power) pair is kept;
        among exact ties the first in grid order.
    """

    def front(key):
        # Sort by power (then fuel); a point is kept if its fuel is strictly
        # below that of every point sorted before it.
        order = np.lexsort((fuel, key), axis=-1)
        f_sorted = np.take_along_axis(fuel, order, axis=-1)
        prev = np.minimum.accumulate(f_sorted, axis=-1)
        prev = np.concatenate([np.full(prev.shape[:-1] + (1,), np.inf), prev[..., :-1]], axis=-1)
        keep_sorted = (f_sorted < prev) & np.isfinite(f_sorted)
        keep = np.zeros_like(keep_sorted)
        np.put_along_axis(keep, order, keep_sorted, axis=-1)
        return keep

    p = np.where(np.isfinite(fuel), power, np.inf)
    keep = front(p)
    if both:
        keep |= front(np.where(np.isfinite(fuel), -power, np.inf))
    return keep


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

    def step_table(self, k: int):
        """All candidates of step ``k`` as a DataFrame (one row per candidate)."""
        import pandas as pd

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
        speeds, ok = _speeds(mode, powertrain, w_out, grid.n_speed)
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


def generate_candidates(
    modes: Sequence[OperatingMode],
    powertrain,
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
    import time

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
    target = np.where(feasible_step, target, 0.0)

    # ---- steps where nothing is feasible at the target (battery limits): bisect
    any_feasible = any_feasible_now()
    redo = np.flatnonzero(~any_feasible & feasible_step & ~braking & (target > 0))
    if redo.size:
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
        any_feasible = any_feasible_now()
    still = np.flatnonzero(~any_feasible)
    for k in still:
        if not reasons[k]:
            reasons[k] = "no admissible control in any operating mode (battery or actuator limits)"
        feasible_step[k] = False
    shortfall = np.where(~braking, np.maximum(t_dem - target, 0.0), 0.0)
    shortfall = np.where(feasible_step, shortfall, np.maximum(t_dem, 0.0))
    shortfall[shortfall < 1e-6] = 0.0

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
            data["battery_power_w"][k, 0] = 0.0
            data["output_torque_nm"][k, 0] = 0.0
            count[k] = 1
        mode_sets.append(
            ModeCandidates(mode, data, count, n_raw, _reference_speeds(mode, w_out))
        )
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
    levels_brake = grid.n_brake_engine if mode.engine_on else grid.n_brake
    fracs = np.linspace(1.0, 0.0, max(levels_brake, 1))
    traction = np.flatnonzero(~braking)
    brake = np.flatnonzero(braking)
    pieces = []  # (step indices, dict of (len, width))
    per_row = _points_per_row(mode, grid)
    for idx, is_brake in ((traction, False), (brake, True)):
        if idx.size == 0:
            continue
        levels = fracs.size if is_brake else 1
        rows_per_chunk = max(1, chunk_points // max(per_row * levels, 1))
        for start in range(0, idx.size, rows_per_chunk):
            ks = idx[start:start + rows_per_chunk]
            if is_brake:
                kk = np.repeat(ks, levels)
                frac = np.tile(fracs, ks.size)
                res = evaluate_mode(mode, powertrain, w_out[kk], target[kk], grid, brake_frac=frac)
                # merge the levels of one step into one row
                res = {name: a.reshape(ks.size, -1) for name, a in res.items()}
            else:
                res = evaluate_mode(mode, powertrain, w_out[ks], target[ks], grid)
            pieces.append((ks, res))
    width = max(p[1]["fuel_rate_g_s"].shape[1] for p in pieces)
    out = {}
    for name in CANDIDATE_FIELDS:
        fill = np.inf if name in ("fuel_rate_g_s", "battery_power_w") else np.nan
        arr = np.full((n, width), fill)
        for ks, res in pieces:
            arr[ks, : res[name].shape[1]] = res[name]
        out[name] = arr
    return out


def _points_per_row(mode: OperatingMode, grid: ControlGrid) -> int:
    ns, m = mode.n_free_speeds, mode.n_free_torques
    n_s = 1 if ns == 0 else (grid.n_speed if ns == 1 else grid.n_speed ** 2)
    n_t = 1 if m == 0 else (grid.n_torque if m == 1 else grid.n_torque_2d ** 2)
    return n_s * n_t
