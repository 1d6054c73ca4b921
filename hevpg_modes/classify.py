"""Mode classification: locked/coupled components, dof, screening, the 14 mode types.

Implements ``MODE_TYPES.md`` (one consistent reading of the thesis's section
3.1.10, which is printed with contradictions).  Every rank and zero test is
exact (sympy Rationals).  For each useful clutch state the module also
derives the *control freedom* -- which speeds and torques remain free once
the cycle fixes the output speed and torque -- as float matrices the DP
evaluates fast (:class:`ControlRelations`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations
from typing import Iterable, Sequence

import numpy as np
import sympy as sp

from .dynamics import Kinematics, a_star_static, kinematics
from .topology import ACTUATORS, COMPONENTS, Topology

#: Mode type id -> name (MODE_TYPES.md).
MODE_TYPE_NAMES: dict[int, str] = {
    1: "2EV",
    2: "fixed gear, engine + 1 MG",
    3: "input split",
    4: "1EV",
    5: "compound split",
    6: "fixed engine gear, 2 MGs free",
    7: "parallel with EVT, engine + 1 MG",
    8: "series",
    9: "fixed gear, engine + 2 MGs",
    10: "EVT, MGs in series",
    11: "EV, 2 DoF",
    12: "output split",
    13: "compound split, 3 DoF",
    14: "engine only",
}

USEFUL, INFEASIBLE, REDUNDANT = "useful", "infeasible", "redundant"
_IDX = {c: i for i, c in enumerate(COMPONENTS)}


def _rank(rows: Sequence[sp.Matrix]) -> int:
    if not rows:
        return 0
    return sp.Matrix.vstack(*rows).rank()


def _is_zero_row(row: sp.Matrix) -> bool:
    return all(v == 0 for v in row)


@dataclass(frozen=True)
class ControlRelations:
    """Speeds and torques of one operating mode as linear maps (numeric fast path).

    With ``u = [ω_out, ω_f1, ...]`` (output speed, then the free speeds) and
    ``v = [T_out, T_f1, ...]`` (output torque, then the free torques)::

        component speeds  [rad/s] = speed_matrix  @ u
        component torques [N m]   = torque_matrix @ v

    rows in :data:`COMPONENTS` order (output, engine, mg1, mg2).  ``T_out`` is
    the torque the gearbox delivers to the final drive, actuator torques act
    on the gearbox, so power balance reads ``Σ_actuators T ω = T_out ω_out``.
    Held (locked) components have zero rows; an idle component has zero
    torque and a NaN speed row when its speed is not fixed by the others.

    Attributes
    ----------
    free_speeds : tuple of str
        Components whose speeds are the free speed controls, e.g. ``("engine",)``.
    free_torques : tuple of str
        Components whose torques are the free torque controls.
    active : tuple of bool
        Per component: carries torque in this mode.
    speed_matrix_exact, torque_matrix_exact : sympy.Matrix
        The same maps, exact, for checks.
    """

    free_speeds: tuple[str, ...]
    free_torques: tuple[str, ...]
    active: tuple[bool, ...]
    locked: tuple[bool, ...]
    speed_matrix_exact: sp.Matrix
    torque_matrix_exact: sp.Matrix
    speed_matrix: np.ndarray = field(repr=False, compare=False)
    torque_matrix: np.ndarray = field(repr=False, compare=False)

    @property
    def n_controls(self) -> int:
        """Number of free controls (speeds + torques)."""
        return len(self.free_speeds) + len(self.free_torques)


def _to_float(matrix: sp.Matrix) -> np.ndarray:
    out = np.empty(matrix.shape)
    for i in range(matrix.rows):
        for j in range(matrix.cols):
            v = matrix[i, j]
            out[i, j] = np.nan if v is sp.nan else float(v)
    return out


def control_relations(
    K: sp.Matrix,
    active: Sequence[bool],
    locked: Sequence[bool],
    held_speed: Sequence[str] = (),
    zero_torque: Sequence[str] = (),
) -> ControlRelations | None:
    """Derive the control freedom of an operating mode from ``K``.

    Parameters
    ----------
    K : sympy.Matrix
        Component speed rows (4 x n_free).
    active, locked : sequence of bool
        Per component (order :data:`COMPONENTS`).
    held_speed : sequence of str
        Components additionally held at zero speed (an engine that is off and
        stopped).  Applied only where the kinematics leave that speed free.
    zero_torque : sequence of str
        Components forced to zero torque (an engine that is off).

    Returns
    -------
    ControlRelations or None
        None when the output cannot be driven in this operating mode.

    Notes
    -----
    Free speeds: the output speed first, then engine, mg1, mg2 added while
    they raise the rank of the active rows.  Free torques: the lossless
    quasi-static balance ``Σ_x y_x V_x = 0`` over the active components
    (``y_out = -T_out``, ``y_a = T_a``), with ``T_out`` first, then engine,
    mg1, mg2 chosen as coordinates of its solution space.
    """
    K_torque = K
    torque_active = tuple(bool(a) and not bool(l) for a, l in zip(active, locked))
    for comp in held_speed:
        row = K[_IDX[comp], :]
        if _is_zero_row(row) or _rank([K[0, :], row]) < 2:
            # Already still, or tied to the output: it cannot be stopped while
            # the vehicle moves, so it spins (unfuelled) at its kinematic speed.
            continue
        # Stopped by control (e.g. MG1 holding the engine at rest), not by a
        # brake: the speeds lose a direction, the torque balance does not.
        K = K * sp.Matrix.hstack(*row.nullspace())
    n_free = K.shape[1]
    locked = tuple(_is_zero_row(K[i, :]) for i in range(4))
    active = tuple(a and not l for a, l in zip(torque_active, locked))
    if locked[0] or not torque_active[0]:
        return None
    speed_idx = [i for i in range(4) if active[i]]
    # --- speeds
    chosen = [0]
    for i in speed_idx[1:]:
        if _rank([K[j, :] for j in chosen + [i]]) > len(chosen):
            chosen.append(i)
    B = sp.Matrix.vstack(*[K[j, :] for j in chosen])  # full row rank
    speed = sp.zeros(4, len(chosen))
    for i in range(4):
        row = K[i, :]
        if locked[i]:
            continue
        # row = c B  ->  Bᵀ cᵀ = rowᵀ
        try:
            sol, params = (B.T).gauss_jordan_solve(row.T)
            if params.shape[0]:
                sol = sol.subs({p: 0 for p in params})
            speed[i, :] = sol.T
        except ValueError:
            speed[i, :] = sp.Matrix([[sp.nan] * len(chosen)])  # idle, speed not fixed
    act_idx = [i for i in range(4) if torque_active[i]]
    K = K_torque
    # --- torques: Σ y_x V_x = 0 over active x
    V = sp.Matrix.hstack(*[K[i, :].T for i in act_idx])  # n_free x a
    Z_list = V.nullspace()
    if not Z_list:
        return None
    Z = sp.Matrix.hstack(*Z_list)  # a x m
    forced = [act_idx.index(_IDX[c]) for c in zero_torque if _IDX[c] in act_idx]
    if forced:
        # restrict to y with the forced coordinates zero
        sub = Z.extract(forced, list(range(Z.shape[1])))
        basis = sub.nullspace()
        if not basis:
            return None
        Z = Z * sp.Matrix.hstack(*basis)
    m = Z.shape[1]
    coords = []
    if Z[0, :].is_zero_matrix:
        return None  # output torque forced to zero: the output cannot be driven
    coords.append(0)
    for pos in range(1, len(act_idx)):
        if len(coords) == m:
            break
        if Z.extract(coords + [pos], list(range(m))).rank() > len(coords):
            coords.append(pos)
    if len(coords) < m:
        return None
    Zs = Z.extract(coords, list(range(m)))
    Y = Z * Zs.inv()  # y = Y y_coords
    # y_out = -T_out: flip the sign of the output row and the output column
    torque = sp.zeros(4, m)
    for r, i in enumerate(act_idx):
        for c in range(m):
            value = Y[r, c]
            if r == 0:
                value = -value
            if c == 0:
                value = -value
            torque[i, c] = value
    free_speeds = tuple(COMPONENTS[j] for j in chosen[1:])
    free_torques = tuple(COMPONENTS[act_idx[p]] for p in coords[1:])
    forced_idx = {_IDX[c] for c in zero_torque}
    active = tuple(a and i not in forced_idx for i, a in enumerate(active))
    return ControlRelations(
        free_speeds=free_speeds,
        free_torques=free_torques,
        active=active,
        locked=locked,
        speed_matrix_exact=speed,
        torque_matrix_exact=torque,
        speed_matrix=_to_float(speed),
        torque_matrix=_to_float(torque),
    )


@dataclass(frozen=True)
class StateClass:
    """Classification of one clutch state.

    Attributes
    ----------
    clutches : tuple of str
        Engaged clutches, sorted.
    dof : int
        Independent speeds of the active components, the output included.
    locked, coupled, active : dict[str, bool]
        Per component (MODE_TYPES.md).
    series_pair : tuple of str or None
        ``("engine", mg)`` when the engine drives a generator in series.
    fixed_ratios : dict[str, sympy.Rational]
        ``"x/y"`` -> speed ratio for unlocked pairs in fixed ratio (``r_xy = 1``).
    status : str
        ``useful``, ``infeasible`` or ``redundant``.
    reason : str
        Why a state is infeasible or redundant (empty when useful).
    mode_type : int or None
        Mode type id (1-14) of a useful state; None if unclassified or not useful.
    mode_name : str or None
    controls : ControlRelations or None
        Control freedom of the state with every active component in use.
    engine_off_controls : ControlRelations or None
        The engine-off operating mode (zero torque; zero speed where the
        kinematics allow) of a state whose engine is coupled or in series.
    engine_off_type : int or None
        Mode type that engine-off operating mode amounts to (1EV, 2EV, ...).
    """

    clutches: tuple[str, ...]
    dof: int
    locked: dict
    coupled: dict
    active: dict
    series_pair: tuple[str, str] | None
    fixed_ratios: dict
    status: str
    reason: str
    mode_type: int | None
    mode_name: str | None
    K: sp.Matrix = field(repr=False)
    A_star: sp.Matrix = field(repr=False)
    controls: ControlRelations | None = field(default=None, repr=False)
    engine_off_controls: ControlRelations | None = field(default=None, repr=False)
    engine_off_type: int | None = None

    @property
    def label(self) -> str:
        """Clutch state written ``CL1+CL3`` (``none`` for no clutch)."""
        return "+".join(self.clutches) if self.clutches else "none"

    def to_dict(self) -> dict:
        """The ``hevpg modes --json`` record of this state."""
        return {
            "clutches": list(self.clutches),
            "dof": int(self.dof),
            "status": self.status,
            "mode_type": self.mode_type,
            "mode_name": self.mode_name,
        }


def _signature(K: sp.Matrix, A_star: sp.Matrix) -> tuple:
    """Kinematics up to a change of basis (column space of K) and static A*."""
    if K.shape[1] == 0:
        space = ()
    else:
        rref, pivots = K.T.rref()
        space = tuple(tuple(rref[i, :]) for i in range(len(pivots)))
    return space, tuple(A_star)


def _mode_type(engine_off: bool, engine_coupled: bool, mgs_coupled: list[str], series: bool, dof: int, r) -> int | None:
    n_mg = len(mgs_coupled)
    if engine_off and not series:
        if n_mg == 1:
            return 4
        if n_mg == 2 and dof == 1:
            return 1
        if n_mg == 2 and dof == 2:
            return 11
        return None
    if series:
        return 8 if n_mg == 1 else None
    if engine_coupled and n_mg == 0 and dof == 1:
        return 14
    if engine_coupled and n_mg == 1 and dof == 1:
        return 2
    if engine_coupled and n_mg == 2 and dof == 1:
        return 9
    if dof == 2 and engine_coupled and n_mg == 2 and r("engine", "output") == 1:
        return 6
    if dof == 2 and engine_coupled and n_mg == 1:
        return 7
    if dof == 2 and engine_coupled and n_mg == 2:
        if r("mg1", "mg2") == 1:
            return 10
        if any(r(mg, "output") == 1 for mg in ("mg1", "mg2")):
            return 3
        if any(r(mg, "engine") == 1 for mg in ("mg1", "mg2")):
            return 12
        return 5
    if dof == 3 and engine_coupled and n_mg == 2:
        return 13
    return None


def _quantities(kin: Kinematics) -> dict:
    K = kin.K
    A_star = a_star_static(kin)
    V = {c: K[i, :] for i, c in enumerate(COMPONENTS)}
    locked = {c: _is_zero_row(V[c]) for c in COMPONENTS}
    coupled = {c: (not locked[c]) and A_star[0, i] != 0 for i, c in enumerate(COMPONENTS)}
    coupled["output"] = not locked["output"]

    def r(x, y):
        return _rank([V[x], V[y]])

    series = None
    if not locked["engine"] and not coupled["engine"]:
        for mg in ("mg1", "mg2"):
            if not locked[mg] and not coupled[mg] and r("engine", mg) == 1:
                series = ("engine", mg)
                break
    active = {c: c == "output" or (c in ACTUATORS and coupled[c]) for c in COMPONENTS}
    if series:
        for c in series:
            active[c] = True
    dof = _rank([V[c] for c in COMPONENTS if active[c]])
    fixed = {}
    for x, y in combinations(COMPONENTS, 2):
        if not locked[x] and not locked[y] and r(x, y) == 1 and kin.K.shape[1]:
            # ratio ω_x / ω_y, from any nonzero entry
            j = next(j for j in range(K.shape[1]) if V[y][j] != 0)
            fixed[f"{x}/{y}"] = sp.nsimplify(V[x][j] / V[y][j])
    return dict(K=K, A_star=A_star, locked=locked, coupled=coupled, series=series, active=active, dof=dof, r=r, fixed=fixed)


def classify_state(topology: Topology, clutches: Iterable[str] = ()) -> StateClass:
    """Classify one clutch state, before redundancy screening.

    The state is ``infeasible`` (vehicle locked, no actuator coupled, or
    dof > 3) or else ``useful`` with a mode type; redundancy needs the other
    states and is decided by :func:`classify_topology`.
    """
    kin = kinematics(topology, clutches)
    q = _quantities(kin)
    clutches = tuple(sorted(set(clutches)))
    locked, coupled, active, series, dof = q["locked"], q["coupled"], q["active"], q["series"], q["dof"]
    mgs_coupled = [m for m in ("mg1", "mg2") if coupled[m]]
    reason = ""
    if locked["output"]:
        reason = "vehicle locked (V_out = 0)"
    elif not any(coupled[a] for a in ACTUATORS):
        reason = "no actuator coupled to the output"
    elif dof > 3:
        reason = f"dof = {dof} > 3"
    common = dict(
        clutches=clutches,
        dof=dof,
        locked=locked,
        coupled=coupled,
        active=active,
        series_pair=series,
        fixed_ratios=q["fixed"],
        K=q["K"],
        A_star=q["A_star"],
    )
    if reason:
        return StateClass(status=INFEASIBLE, reason=reason, mode_type=None, mode_name=None, **common)
    engine_off = locked["engine"] or (not coupled["engine"] and series is None)
    mode = _mode_type(engine_off, coupled["engine"], mgs_coupled, series is not None, dof, q["r"])
    active_flags = [active[c] for c in COMPONENTS]
    locked_flags = [locked[c] for c in COMPONENTS]
    controls = control_relations(q["K"], active_flags, locked_flags)
    off_controls, off_type = None, None
    if not engine_off:
        off_controls = control_relations(q["K"], active_flags, locked_flags, held_speed=("engine",), zero_torque=("engine",))
        if off_controls is not None:
            off_type = _engine_off_type(off_controls)
    return StateClass(
        status=USEFUL,
        reason="",
        mode_type=mode,
        mode_name=MODE_TYPE_NAMES.get(mode) if mode else "unclassified",
        controls=controls,
        engine_off_controls=off_controls,
        engine_off_type=off_type,
        **common,
    )


def _engine_off_type(rel: ControlRelations) -> int | None:
    """Mode type of an engine-off operating mode: which MGs can still drive the output."""
    T = rel.torque_matrix_exact
    S = rel.speed_matrix_exact
    mgs = [m for m in ("mg1", "mg2") if rel.active[_IDX[m]] and not T[_IDX[m], :].is_zero_matrix]
    mgs = [m for m in mgs if not S[_IDX[m], :].is_zero_matrix]
    dof = 1 + len(rel.free_speeds)
    if len(mgs) == 1:
        return 4
    if len(mgs) == 2:
        return 1 if dof == 1 else 11
    return None


@dataclass(frozen=True)
class TopologyClasses:
    """Classification of every clutch state of a topology."""

    topology: Topology
    states: tuple[StateClass, ...]

    def useful(self) -> list[StateClass]:
        """The useful states, in enumeration order."""
        return [s for s in self.states if s.status == USEFUL]

    def state(self, clutches: Iterable[str]) -> StateClass:
        """The classification of the state with exactly these clutches."""
        key = tuple(sorted(set(clutches)))
        for s in self.states:
            if s.clutches == key:
                return s
        raise KeyError(f"no clutch state {list(key)} in topology {self.topology.name!r}")

    def to_dict(self) -> dict:
        """The ``hevpg modes --json`` object."""
        return {"topology": self.topology.name, "states": [s.to_dict() for s in self.states]}

    def to_frame(self):
        """One row per clutch state (pandas DataFrame)."""
        import pandas as pd

        rows = []
        for s in self.states:
            c = s.controls
            rows.append(
                {
                    "clutches": s.label,
                    "n_clutches": len(s.clutches),
                    "dof": s.dof,
                    "status": s.status,
                    "mode_type": s.mode_type,
                    "mode_name": s.mode_name,
                    "engine_off_type": s.engine_off_type,
                    "free_speeds": ",".join(c.free_speeds) if c else "",
                    "free_torques": ",".join(c.free_torques) if c else "",
                    "locked": ",".join(k for k, v in s.locked.items() if v),
                    "reason": s.reason,
                }
            )
        return pd.DataFrame(rows)


def all_states(topology: Topology) -> list[tuple[str, ...]]:
    """Every subset of the declared clutches, by size then name."""
    names = topology.clutch_names
    return [tuple(c) for n in range(len(names) + 1) for c in combinations(names, n)]


def classify_topology(topology: Topology) -> TopologyClasses:
    """Classify every clutch state of ``topology`` and screen out redundant ones.

    A state is redundant when another state with fewer engaged clutches has
    the same component kinematics (``K`` up to a change of basis) and the same
    static ``A*``; the one with fewest clutches is kept.  Among states of the
    same size with the same kinematics, the first by name is kept (a
    departure from the literal rule of MODE_TYPES.md, documented in
    docs/modes.md).
    """
    raw = [classify_state(topology, s) for s in all_states(topology)]
    kept: dict[tuple, StateClass] = {}
    result = []
    for s in raw:  # ordered by number of clutches
        if s.status == USEFUL:
            sig = _signature(s.K, s.A_star)
            first = kept.get(sig)
            if first is not None:
                # MODE_TYPES.md says "fewer clutches"; two states of the same
                # size with the same kinematics are the same state too (e.g.
                # {S1-S2, S1-R2} and {S1-S2, S2-R2} both lock PG2 to S1), so
                # the first in (size, name) order is kept.
                same = "" if len(first.clutches) < len(s.clutches) else " (same number of clutches; first kept)"
                s = StateClass(
                    **{
                        **s.__dict__,
                        "status": REDUNDANT,
                        "reason": f"same kinematics and A* as {first.label}{same}",
                        "mode_type": None,
                        "mode_name": None,
                        "controls": None,
                        "engine_off_controls": None,
                        "engine_off_type": None,
                    }
                )
            else:
                kept[sig] = s
        result.append(s)
    return TopologyClasses(topology=topology, states=tuple(result))
