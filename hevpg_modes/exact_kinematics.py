"""Fast exact kinematics and classification for the exhaustive enumeration.

The foundation's :func:`hevpg_modes.classify.classify_state` does the mode
classification with sympy matrices, a few milliseconds per state.  The
enumeration needs millions of states, so this module redoes the same
computation with Python integers and :class:`fractions.Fraction` only, in two
steps that can be cached separately:

1. **Partition kinematics** (:func:`node_speed_rows`).  A clutch state merges
   the nodes (and ground) into a *partition*.  Its speed basis ``N`` (the null
   space of the Willis rows over the node groups, MODE_TYPES.md) depends on
   the partition and the ratios only, never on where the components sit, so
   it is computed once per partition and shared by every layout.  The rows
   are scaled to primitive integer vectors.
2. **Component kinematics up to a change of basis** (:func:`column_space_key`).
   A layout picks four rows of ``N`` (output, engine, MG1, MG2): ``K = E N``.
   Everything :func:`classify_state` derives -- locked, coupled (through the
   static ``A*``), the series pair, ``r_xy``, dof, the mode type, the control
   freedom -- is invariant under ``K -> K T`` (``T`` invertible) and so is a
   function of the column space of ``K``.  For the static ``A*`` this holds
   because ``A* = B (Bᵀ J B)⁻¹ Bᵀ`` for any basis ``B`` of that column space
   (``J`` the component inertias; see :func:`classify_key`).  The canonical
   form of the column space (integer reduced row echelon form of ``Kᵀ``) is
   therefore both the cache key of the classification and the redundancy
   signature (the foundation's ``_signature``: ``K`` up to basis and ``A*``).

:func:`classify_key` then classifies one column space exactly, reusing the
foundation's rule table :func:`hevpg_modes.classify._mode_type`, so the two
paths cannot drift apart in their rules; the tests check that they agree state
by state.

References
----------
MODE_TYPES.md (this project's reading of thesis section 3.1.10); thesis
eq. 3.11-3.17 for ``A*``.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache
from math import gcd, lcm
from typing import Mapping, Sequence

from .classify import INFEASIBLE, MODE_TYPE_NAMES, USEFUL, _mode_type
from .topology import COMPONENTS, default_inertias

#: Integer row vector (one entry per free speed or per basis vector).
IntRow = tuple[int, ...]

_OUT, _ENG, _MG1, _MG2 = range(4)


# ---------------------------------------------------------------------------
# small exact linear algebra (integers / Fractions)
# ---------------------------------------------------------------------------


def _primitive(row: Sequence[int]) -> IntRow:
    """Divide an integer vector by the gcd of its entries (sign kept)."""
    g = 0
    for x in row:
        g = gcd(g, x)
    if g in (0, 1):
        return tuple(row)
    return tuple(x // g for x in row)


def _to_int_row(row: Sequence[Fraction]) -> IntRow:
    """Smallest integer multiple of a rational vector with the same direction."""
    den = 1
    for x in row:
        den = den * x.denominator // gcd(den, x.denominator)
    return _primitive([int(x * den) for x in row])


def rank(rows: Sequence[Sequence[int]]) -> int:
    """Exact rank of a list of integer (or Fraction) row vectors."""
    m = [list(r) for r in rows if any(r)]
    if not m:
        return 0
    ncols = len(m[0])
    r = 0
    for c in range(ncols):
        p = next((i for i in range(r, len(m)) if m[i][c] != 0), None)
        if p is None:
            continue
        m[r], m[p] = m[p], m[r]
        pr = m[r]
        pv = pr[c]
        for i in range(r + 1, len(m)):
            f = m[i][c]
            if f:
                m[i] = [pv * x - f * y for x, y in zip(m[i], pr)]
        r += 1
        if r == len(m):
            break
    return r


def nullspace(rows: Sequence[Sequence[int]], ncols: int) -> list[IntRow]:
    """Integer basis of ``{x : rows · x = 0}``, exact.

    Fraction-free reduction to a row echelon form with zeros above and below
    each pivot; free variable ``f`` in turn set to the lcm of the pivots
    (the others to 0), which makes every pivot variable an integer.

    Parameters
    ----------
    rows : sequence of integer vectors, each of length ``ncols``
    ncols : int

    Returns
    -------
    list of primitive integer vectors of length ``ncols`` (empty if only 0).
    """
    m = [list(r) for r in rows if any(r)]
    n = len(m)
    pivots: list[int] = []
    r = 0
    for c in range(ncols):
        if r == n:
            break
        p = r
        while p < n and not m[p][c]:
            p += 1
        if p == n:
            continue
        if p != r:
            m[r], m[p] = m[p], m[r]
        pr = m[r]
        pv = pr[c]
        for i in range(n):
            if i != r:
                fi = m[i][c]
                if fi:
                    m[i] = list(_primitive([pv * x - fi * y for x, y in zip(m[i], pr)]))
        pivots.append(c)
        r += 1
    basis = []
    pivot_set = set(pivots)
    for fc in range(ncols):
        if fc in pivot_set:
            continue
        L = 1
        for i, pc in enumerate(pivots):
            if m[i][fc]:
                L = lcm(L, abs(m[i][pc]))
        v = [0] * ncols
        v[fc] = L
        for i, pc in enumerate(pivots):
            if m[i][fc]:
                v[pc] = -m[i][fc] * L // m[i][pc]
        basis.append(_primitive(v))
    return basis


def _det(M: list[list[int]]) -> int:
    """Determinant of a square integer matrix (Bareiss, exact)."""
    n = len(M)
    if n == 0:
        return 1
    a = [list(r) for r in M]
    sign, prev = 1, 1
    for k in range(n - 1):
        if a[k][k] == 0:
            p = next((i for i in range(k + 1, n) if a[i][k] != 0), None)
            if p is None:
                return 0
            a[k], a[p] = a[p], a[k]
            sign = -sign
        for i in range(k + 1, n):
            for j in range(k + 1, n):
                a[i][j] = (a[i][j] * a[k][k] - a[i][k] * a[k][j]) // prev
        prev = a[k][k]
    return sign * a[n - 1][n - 1]


# ---------------------------------------------------------------------------
# step 1: kinematics of a partition
# ---------------------------------------------------------------------------


def ratio_pair(ratio) -> tuple[int, int]:
    """``(R, S)`` integers of a ring-to-sun ratio ``k = R/S`` in lowest terms."""
    q = Fraction(str(ratio)) if isinstance(ratio, float) else Fraction(ratio)
    if q <= 1:
        raise ValueError(f"ring_to_sun must be > 1, got {ratio!r}")
    return q.numerator, q.denominator


def node_speed_rows(labels: Sequence[int], ratios: Sequence[tuple[int, int]]) -> tuple[IntRow, ...]:
    """Speed row of every node for one partition (``N`` of MODE_TYPES.md, per node).

    Parameters
    ----------
    labels : sequence of int, length ``3 n + 1``
        Block label of each node (gear ``p`` has nodes ``3p`` = S, ``3p+1`` = R,
        ``3p+2`` = C) and, last, of ground; nodes with ground's label are held.
    ratios : sequence of (R, S)
        Ring and sun teeth (or any integers in that ratio) of each gear.

    Returns
    -------
    tuple of integer tuples
        Node speeds as ``row · ξ`` for the free speeds ``ξ`` (zero rows for
        held nodes).  The basis is the exact null space of the Willis rows
        ``S ω_S + R ω_R - (R + S) ω_C = 0`` over the node groups.
    """
    n_nodes = len(labels) - 1
    ground = labels[-1]
    blocks = sorted({labels[i] for i in range(n_nodes) if labels[i] != ground})
    index = {b: i for i, b in enumerate(blocks)}
    constraints = []
    for p, (R, S) in enumerate(ratios):
        row = [0] * len(blocks)
        for node, coeff in ((3 * p, S), (3 * p + 1, R), (3 * p + 2, -(R + S))):
            lab = labels[node]
            if lab != ground:
                row[index[lab]] += coeff
        if any(row):
            constraints.append(row)
    basis = nullspace(constraints, len(blocks)) if blocks else []
    f = len(basis)
    zero = (0,) * f
    rows = []
    for node in range(n_nodes):
        lab = labels[node]
        rows.append(zero if lab == ground else tuple(v[index[lab]] for v in basis))
    return tuple(rows)


# ---------------------------------------------------------------------------
# step 2: column space of K (cache key and redundancy signature)
# ---------------------------------------------------------------------------


def column_space_key(K: Sequence[IntRow]) -> tuple[IntRow, ...]:
    """Canonical basis of the column space of ``K`` (4 x f integer rows).

    Returns the rows of the reduced row echelon form of ``Kᵀ``, each scaled to
    a primitive integer vector with a positive pivot: a canonical form of the
    space of component speed vectors ``(ω_out, ω_e, ω_mg1, ω_mg2)`` the state
    allows, so two states have the same key exactly when their ``K`` are equal
    up to a change of basis of the free speeds.  Fraction-free elimination on
    Python integers (exact; the entries stay small for 4 columns).
    """
    rows = [list(v) for v in zip(*K) if any(v)]
    n = len(rows)
    if not n:
        return ()
    pivots = []
    r = 0
    for c in range(4):
        p = r
        while p < n and not rows[p][c]:
            p += 1
        if p == n:
            continue
        if p != r:
            rows[r], rows[p] = rows[p], rows[r]
        pr = rows[r]
        pv = pr[c]
        for i in range(n):
            if i != r:
                ri = rows[i]
                fi = ri[c]
                if fi:
                    rows[i] = [pv * x - fi * y for x, y in zip(ri, pr)]
        pivots.append(c)
        r += 1
        if r == n:
            break
    out = []
    for i in range(r):
        row = rows[i]
        g = gcd(*row)
        if row[pivots[i]] < 0:
            g = -g
        out.append(tuple(row) if g == 1 else tuple([x // g for x in row]))
    return tuple(out)


# ---------------------------------------------------------------------------
# classification of one column space
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class KeyClass:
    """Classification of a clutch state from its component kinematics.

    Same meaning as the fields of :class:`hevpg_modes.classify.StateClass`
    (before redundancy screening); flags are tuples in :data:`COMPONENTS`
    order (output, engine, mg1, mg2).

    Attributes
    ----------
    status : str
        ``useful`` or ``infeasible``.
    reason : str
    dof : int
    locked, coupled, active : tuple of bool
    series_mg : str or None
        The generator MG of a series pair.
    mode_type : int or None
    mode_name : str or None
        ``"unclassified"`` for a useful state that matches no type.
    free_speeds, free_torques : tuple of str
        Control freedom with every active component in use (empty if the
        foundation's :func:`control_relations` returns None).
    engine_off_type : int or None
        Type of the engine-off operating mode (zero torque, held at rest where
        the kinematics allow) of a state whose engine is on.
    """

    status: str
    reason: str
    dof: int
    locked: tuple[bool, ...]
    coupled: tuple[bool, ...]
    active: tuple[bool, ...]
    series_mg: str | None
    mode_type: int | None
    mode_name: str | None
    free_speeds: tuple[str, ...] = ()
    free_torques: tuple[str, ...] = ()
    engine_off_type: int | None = None


def component_inertias(final_drive="3.95", overrides: Mapping[str, object] | None = None) -> tuple[Fraction, ...]:
    """Component inertias [kg m^2] as Fractions, in :data:`COMPONENTS` order.

    The thesis values of :func:`hevpg_modes.topology.default_inertias` (the
    vehicle reflected through ``final_drive``); they enter the static ``A*``
    and so the *coupled* test, exactly as in :func:`classify_state`.
    """
    return _component_inertias(str(final_drive), tuple(sorted((k, str(v)) for k, v in (overrides or {}).items())))


@lru_cache(maxsize=16)
def _component_inertias(final_drive: str, overrides: tuple) -> tuple[Fraction, ...]:
    import sympy as sp

    values = default_inertias(sp.Rational(final_drive))
    for k, v in overrides:
        values[k] = sp.Rational(v)
    return tuple(Fraction(int(sp.Rational(values[c]).p), int(sp.Rational(values[c]).q)) for c in COMPONENTS)


def _reduce(basis: list, v: Sequence[int]):
    """Reduce ``v`` by an echelon ``basis`` of ``(pivot, row)``; None if ``v`` depends on it.

    Each row of ``basis`` is zero at the pivots of the rows before it (it was
    reduced by them when added), so one pass in insertion order clears every
    pivot of ``v``.
    """
    v = list(v)
    for p, b in basis:
        x = v[p]
        if x:
            bp = b[p]
            v = [bp * a - x * c for a, c in zip(v, b)]
    for p, x in enumerate(v):
        if x:
            return p, v
    return None


def _greedy_rows(rows: Sequence[Sequence], start: Sequence[int], candidates: Sequence[int]) -> list[int]:
    """Indices picked left to right while they raise the rank (start always kept)."""
    basis: list = []
    chosen = []
    for i in list(start) + list(candidates):
        red = _reduce(basis, rows[i])
        if red is not None:
            basis.append(red)
            chosen.append(i)
        elif i in start:
            chosen.append(i)
    return chosen


def _rank_rows(rows: Sequence[Sequence[int]]) -> int:
    basis: list = []
    for v in rows:
        red = _reduce(basis, v)
        if red is not None:
            basis.append(red)
    return len(basis)


def _rank2(a: Sequence[int], b: Sequence[int]) -> int:
    """Rank of two integer vectors (``r_xy`` of MODE_TYPES.md)."""
    i = next((k for k, x in enumerate(a) if x), None)
    if i is None:
        return 1 if any(b) else 0
    if not any(b):
        return 1
    ai, bi = a[i], b[i]
    return 1 if all(ai * y == bi * x for x, y in zip(a, b)) else 2


def _controls(V, active, locked, hold_engine: bool):
    """Names of the free controls, replaying :func:`classify.control_relations`.

    Returns ``(free_speeds, free_torques, active_after, locked_after, torque_nonzero)``
    or None where the foundation returns None.
    """
    torque_active = tuple(a and not l for a, l in zip(active, locked))
    Vs = list(V)
    if hold_engine:
        row = V[_ENG]
        if any(row) and _rank2(V[_OUT], row) == 2:
            basis = nullspace([row], len(row))  # f x (f-1) as columns
            Vs = [tuple(sum(v[k] * b[k] for k in range(len(v))) for b in basis) for v in V]
    locked2 = tuple(not any(v) for v in Vs)
    active2 = tuple(a and not l for a, l in zip(torque_active, locked2))
    if locked2[_OUT] or not torque_active[_OUT]:
        return None
    speed_idx = [i for i in range(4) if active2[i]]
    chosen = _greedy_rows(Vs, [0], speed_idx[1:])
    act_idx = [i for i in range(4) if torque_active[i]]
    forced = [p for p, i in enumerate(act_idx) if hold_engine and i == _ENG]
    keep = [p for p in range(len(act_idx)) if p not in forced]
    # Σ y_x V_x = 0 over the torque-active x (original K), forced y = 0
    f = len(V[0])
    cols = [V[act_idx[p]] for p in keep]
    system = [[cols[q][j] for q in range(len(keep))] for j in range(f)]
    sub = nullspace(system, len(keep)) if keep else []
    if not sub:
        return None
    Z = []  # a x m, rows per act position
    for p in range(len(act_idx)):
        if p in forced:
            Z.append((0,) * len(sub))
        else:
            q = keep.index(p)
            Z.append(tuple(v[q] for v in sub))
    if not any(Z[0]):
        return None
    m = len(sub)
    basis = [_reduce([], Z[0])]
    coords = [0]
    for pos in range(1, len(act_idx)):
        if len(coords) == m:
            break
        red = _reduce(basis, Z[pos])
        if red is not None:
            basis.append(red)
            coords.append(pos)
    if len(coords) < m:
        return None
    free_speeds = tuple(COMPONENTS[j] for j in chosen[1:])
    free_torques = tuple(COMPONENTS[act_idx[p]] for p in coords[1:])
    torque_nonzero = [False] * 4
    for p, i in enumerate(act_idx):
        torque_nonzero[i] = any(Z[p])
    active_final = tuple(a and not (hold_engine and i == _ENG) for i, a in enumerate(active2))
    return free_speeds, free_torques, active_final, locked2, tuple(torque_nonzero)


def _engine_off_type(result) -> int | None:
    """Replay of :func:`classify._engine_off_type` on the names and flags."""
    free_speeds, _, active, locked, torque_nonzero = result
    mgs = [i for i in (_MG1, _MG2) if active[i] and torque_nonzero[i] and not locked[i]]
    dof = 1 + len(free_speeds)
    if len(mgs) == 1:
        return 4
    if len(mgs) == 2:
        return 1 if dof == 1 else 11
    return None


def classify_key(
    key: Sequence[IntRow], inertias: Sequence[Fraction] | None = None, max_dof: int = 3
) -> KeyClass:
    """Classify a state from the canonical column space of its ``K``.

    Parameters
    ----------
    key : sequence of integer 4-vectors
        A basis ``B`` (rows) of the space of component speed vectors, e.g.
        :func:`column_space_key`; ``K = Bᵀ`` is then a valid component matrix.
    inertias : sequence of Fraction, optional
        Component inertias [kg m^2] (:func:`component_inertias` by default).
    max_dof : int
        States with ``dof > max_dof`` are infeasible (MODE_TYPES.md: 3).

    Notes
    -----
    The static limit of ``A*`` (MODE_TYPES.md, :func:`dynamics.a_star_static`)
    is ``K W (Wᵀ Kᵀ J K W)⁻¹ Wᵀ Kᵀ`` with ``W`` a basis of the row space of
    ``K`` and ``J`` the component inertias; ``K W`` is a basis of the column
    space, so with ``K = Bᵀ`` it is ``Bᵀ G⁻¹ B``, ``G = B J Bᵀ``.  Only its
    output row is needed: ``A*[out, x] = uᵀ b_x`` with ``G u = b_out``.
    """
    cache = key_class_cache(tuple(inertias or _default_inertias()), int(max_dof))
    key = tuple(tuple(r) for r in key)
    kc = cache.get(key)
    if kc is None:
        kc = cache[key] = _classify_key(key, tuple(inertias or _default_inertias()), int(max_dof))
    return kc


@lru_cache(maxsize=1)
def _default_inertias() -> tuple[Fraction, ...]:
    return component_inertias()


_KEY_CACHES: dict = {}


def key_class_cache(inertias: tuple[Fraction, ...], max_dof: int) -> dict:
    """The per-process dict ``key -> KeyClass`` for these inertias and dof bound.

    Callers in a hot loop fetch it once and use ``dict.get`` (hashing the
    key only), falling back to :func:`classify_key` on a miss.
    """
    return _KEY_CACHES.setdefault((inertias, max_dof), {})


@lru_cache(maxsize=16)
def _integer_weights(inertias: tuple[Fraction, ...]) -> tuple[int, ...]:
    """Inertias times the lcm of their denominators (positive integers, same ratios)."""
    den = 1
    for w in inertias:
        den = lcm(den, w.denominator)
    return tuple(int(w * den) for w in inertias)


def _classify_key(key, inertias, max_dof) -> KeyClass:
    r = len(key)
    V = [tuple(key[i][c] for i in range(r)) for c in range(4)]  # component rows of K = Bᵀ
    locked = tuple(not any(v) for v in V)
    coupled = [False] * 4
    if not locked[_OUT]:
        # A*[out, x] = b_outᵀ G⁻¹ b_x with G = Σ_c I_c b_c b_cᵀ (positive definite).
        # Integer weights (inertias times a common denominator) and Cramer's
        # rule: z = det(G) G⁻¹ b_out, so A*[out, x] ≠ 0  <=>  z · b_x ≠ 0.
        weights = _integer_weights(inertias)
        G = [[sum(weights[c] * key[i][c] * key[j][c] for c in range(4)) for j in range(r)] for i in range(r)]
        b = V[_OUT]
        z = [_det([[b[i] if j == col else G[i][j] for j in range(r)] for i in range(r)]) for col in range(r)]
        for c in range(1, 4):
            coupled[c] = (not locked[c]) and sum(z[i] * V[c][i] for i in range(r)) != 0
        coupled[_OUT] = True

    def rr(x: str, y: str) -> int:
        return _rank2(V[COMPONENTS.index(x)], V[COMPONENTS.index(y)])

    series_mg = None
    if not locked[_ENG] and not coupled[_ENG]:
        for mg, i in (("mg1", _MG1), ("mg2", _MG2)):
            if not locked[i] and not coupled[i] and rr("engine", mg) == 1:
                series_mg = mg
                break
    active = [i == _OUT or coupled[i] for i in range(4)]
    if series_mg:
        active[_ENG] = True
        active[COMPONENTS.index(series_mg)] = True
    dof = _rank_rows([V[i] for i in range(4) if active[i]])
    common = dict(dof=dof, locked=locked, coupled=tuple(coupled), active=tuple(active), series_mg=series_mg)
    reason = ""
    if locked[_OUT]:
        reason = "vehicle locked (V_out = 0)"
    elif not any(coupled[1:]):
        reason = "no actuator coupled to the output"
    elif dof > max_dof:
        reason = f"dof = {dof} > {max_dof}"
    if reason:
        return KeyClass(status=INFEASIBLE, reason=reason, mode_type=None, mode_name=None, **common)
    engine_off = locked[_ENG] or (not coupled[_ENG] and series_mg is None)
    mgs_coupled = [m for m, i in (("mg1", _MG1), ("mg2", _MG2)) if coupled[i]]
    mode = _mode_type(engine_off, coupled[_ENG], mgs_coupled, series_mg is not None, dof, rr)
    ctrl = _controls(V, active, locked, hold_engine=False)
    off_type = None
    if not engine_off:
        off = _controls(V, active, locked, hold_engine=True)
        if off is not None:
            off_type = _engine_off_type(off)
    return KeyClass(
        status=USEFUL,
        reason="",
        mode_type=mode,
        mode_name=MODE_TYPE_NAMES.get(mode) if mode else "unclassified",
        free_speeds=ctrl[0] if ctrl else (),
        free_torques=ctrl[1] if ctrl else (),
        engine_off_type=off_type,
        **common,
    )
