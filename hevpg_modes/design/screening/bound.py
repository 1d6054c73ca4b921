"""Per-design lower bounds, followability and SoC feasibility from the per-mode summaries, for all classes at once.

For the energy-counting battery the total fuel of any admissible trajectory
of a design (engine fuel plus the equivalent fuel ``ρ (SoC_0 - SoC_N)`` of
the net SoC change) satisfies, for every ``μ >= ρ`` under the charge-sustaining
condition ``SoC_N >= SoC_0`` (and for ``μ = ρ`` with a free final SoC),

``total >= Σ_k min_{m in design} min_c [fuel_c dt - μ ΔSoC_c]``

(docs/dp.md §6 with the SoC window relaxed; shift costs only add).  Each
inner minimum is a per-step, per-mode value (:class:`ModeSummary`), so the
bound of a design is a min over its modes and a sum over steps: a few
vectorised gathers over all designs.  The DP's result is an admissible
trajectory, so a design whose bound exceeds the k-th best DP total cannot be
in the top k.

With the physical transition costs on (the DP's default) the ranked total
also holds the cost of every change of mode, which those per-step minima
cannot see.  :func:`transition_bounds` keeps the mode sequence: for a fixed
``μ`` the relaxation above decouples the steps except through the mode, so a
DP over the class's modes alone (stage cost ``g_m,k(μ)``, edge cost a lower
bound of what the DP books on a change, from per-mode, per-step smallest
speeds) is still a lower bound (docs/screening.md, "The transition bound").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the types only: the bounds are numpy over the stacked summaries
    from hevpg_modes.components.battery import Battery
    from hevpg_modes.design.screening.modes_cache import ModeSummary
    from hevpg_modes.energy.transition_costs import TransitionCostModel

__all__ = ["grouped_table", "ModeTable", "ClassBounds", "mode_table", "class_bounds", "change_cost_lower_g", "transition_bounds"]

_CHUNK = 256
#: Working-set budget of :func:`transition_bounds` per chunk of classes [float64 values].
_TIGHT_BUDGET = 2_000_000
#: Multipliers of the transition bound: the plain bound's best, its two neighbours on the grid, and the
#: points between them at this fraction of a grid step (stage costs interpolated: see _stage_costs).
_TIGHT_STEP = 0.25
_TIGHT_MUS = 2 * round(1 / _TIGHT_STEP) + 1


@dataclass
class ModeTable:
    """Per-mode summaries stacked (one extra padding mode at the end).

    Attributes
    ----------
    relation_keys : list of str
    mode_types : list of int or None
    feasible : list of array (M + 1, n_c) per cycle
    lagrangian : list of array (n_mu, M + 1, n_c) per cycle
    max_charge : list of array (M + 1, n_c) per cycle
    engine_on : array of bool (M + 1,)
        The mode fuels the engine (padding: False).
    min_speed : list of array (M + 1, 3, n_c) per cycle [rad/s]
        :attr:`ModeSummary.min_speed` (0 where a summary has none, and for the padding mode).
    reference_ratio : array (M + 1, 3) [-]
        :attr:`ModeSummary.reference_ratio` (NaN where a summary has none, and for the padding mode).
    """

    relation_keys: list
    mode_types: list
    feasible: list
    lagrangian: list
    max_charge: list
    engine_on: np.ndarray | None = None
    min_speed: list | None = None
    reference_ratio: np.ndarray | None = None

    @property
    def n_modes(self) -> int:
        """Number of distinct modes."""
        return len(self.relation_keys)


def mode_table(per_key: dict) -> tuple[ModeTable, dict]:
    """Stack the summaries of :func:`~hevpg_modes.design.screening.modes_cache.summarise_keys`.

    Parameters
    ----------
    per_key : dict
        Column-space key -> list of ``(relation key, engine_on, mode_type, summaries)``.

    Returns
    -------
    ModeTable, dict
        The table and ``key -> tuple of mode indices``.
    """
    index: dict = {}
    summaries: list[Sequence[ModeSummary]] = []
    types: list[int | None] = []
    engine_on: list[bool] = []
    key_modes = {}
    for key in sorted(per_key):
        ids = []
        for rk, on, mtype, summ in per_key[key]:
            if rk not in index:
                index[rk] = len(summaries)
                summaries.append(summ)
                types.append(mtype)
                engine_on.append(bool(on))
            ids.append(index[rk])
        key_modes[key] = tuple(ids)
    n_cycles = len(summaries[0]) if summaries else 0
    feas, lag, mch, speed = [], [], [], []
    n_modes = len(summaries)
    ratio = np.full((n_modes + 1, 3), np.nan)
    for i, s in enumerate(summaries):
        if s and s[0].reference_ratio is not None:
            ratio[i] = s[0].reference_ratio
    for c in range(n_cycles):
        first = summaries[0][c]
        n_mu, n = first.lagrangian.shape
        # Filled in place, padding mode last: no stacked intermediate copies (a 3-PG table is GBs).
        f = np.zeros((n_modes + 1, n), dtype=bool)
        g = np.full((n_mu, n_modes + 1, n), np.inf, dtype=first.lagrangian.dtype)
        h = np.full((n_modes + 1, n), -np.inf)
        w = np.zeros((n_modes + 1, 3, n), dtype=np.float16)
        for i, s in enumerate(summaries):
            f[i], g[:, i], h[i] = s[c].feasible, s[c].lagrangian, s[c].max_charge
            if s[c].min_speed is not None:
                w[i] = s[c].min_speed
        feas.append(f)
        lag.append(g)
        mch.append(h)
        speed.append(w)
    return ModeTable(list(index), types, feas, lag, mch, np.array(engine_on + [False]), speed, ratio), key_modes


@dataclass
class ClassBounds:
    """Per class and cycle: followability, unmet steps, the lower bound and SoC feasibility.

    Attributes
    ----------
    followable : array of bool (n_classes,)
        Some mode meets the demand at every step of every cycle.
    unmet_steps : array of int (n_classes, n_cycles)
    lower_bound : array (n_classes, n_cycles) [g]
        inf where not followable.
    soc_infeasible : array of bool (n_classes,)
        Charging as hard as possible cannot meet the final SoC bound (some cycle).
    """

    followable: np.ndarray
    unmet_steps: np.ndarray
    lower_bound: np.ndarray
    soc_infeasible: np.ndarray


def _padded(class_modes: list, pad: int) -> np.ndarray:
    width = max((len(m) for m in class_modes), default=1)
    out = np.full((len(class_modes), width), pad, dtype=np.int64)
    for i, m in enumerate(class_modes):
        out[i, : len(m)] = m
    return out


def _soc_infeasible(mch: np.ndarray, soc0: float, low_end: float, soc_min: float, soc_max: float) -> np.ndarray:
    """The boundary line of docs/dp.md §4 for many designs (energy-counting battery): ``b_0 > SoC_0``."""
    n = mch.shape[1]
    b = np.full(mch.shape[0], max(low_end, soc_min))
    bad = b > soc_max + 1e-12
    for k in range(n - 1, -1, -1):
        step = np.where(np.isfinite(mch[:, k]), mch[:, k], 0.0)
        b = np.maximum(b - step, soc_min)
        bad |= b > soc_max + 1e-12
    return bad | (b > soc0 + 1e-12)


def grouped_table(table: ModeTable, groups: Sequence[Sequence[int]]) -> ModeTable:
    """A table whose row ``j`` stands for the modes ``groups[j]`` together, for :func:`class_bounds`.

    A class's bound needs, per step, only whether some mode of it meets the
    demand, the smallest Lagrangian cost and the largest charge over its
    modes; over a union of groups those are the ``any``, ``min`` and ``max``
    of the groups' own.  A class is a union of column-space keys, fewer than
    its modes (a 2-PG one-link space: 7 keys and 12 modes a class), so its
    bound over the keys' rows gathers fewer rows and is the same number.
    Only ``feasible``, ``lagrangian`` and ``max_charge`` are filled.

    Parameters
    ----------
    table : ModeTable
    groups : sequence of sequence of int
        Mode indices of each row.

    Returns
    -------
    ModeTable
        ``len(groups)`` rows and the padding row.
    """
    idx = _padded(list(groups), table.n_modes)
    feas, lag, mch = [], [], []
    for c in range(len(table.feasible)):
        f, g, h = table.feasible[c], table.lagrangian[c], table.max_charge[c]
        pad_f = np.zeros((1, f.shape[1]), dtype=bool)
        feas.append(np.concatenate([f[idx].any(axis=1), pad_f]))
        rows = np.full((g.shape[0], idx.shape[0] + 1, g.shape[2]), np.inf, dtype=g.dtype)
        for start in range(0, idx.shape[0], _CHUNK * 16):  # bounded gathers: a 3-PG table is GBs
            part = idx[start:start + _CHUNK * 16]
            for m in range(g.shape[0]):
                rows[m, start:start + part.shape[0]] = g[m][part].min(axis=1)
        lag.append(rows)
        mch.append(np.concatenate([h[idx].max(axis=1), np.full((1, h.shape[1]), -np.inf)]))
    return ModeTable([None] * idx.shape[0], [None] * idx.shape[0], feas, lag, mch)


def class_bounds(table: ModeTable, class_modes: list, battery: Battery, soc0: float, soc_final: str) -> ClassBounds:
    """Bounds of every design class (vectorised in chunks of classes).

    Parameters
    ----------
    table : ModeTable
    class_modes : list of sequence of int
        Mode indices of each class.
    battery : Battery
        Its window [-].
    soc0 : float
        Initial SoC [-] (also the sustain target).
    soc_final : {"sustain", "free"}

    Returns
    -------
    ClassBounds
    """
    n_cls, n_cyc = len(class_modes), len(table.feasible)
    follow = np.ones(n_cls, dtype=bool)
    unmet = np.zeros((n_cls, n_cyc), dtype=np.int64)
    lb = np.full((n_cls, n_cyc), np.inf)
    soc_bad = np.zeros(n_cls, dtype=bool)
    low_end = soc0 if soc_final == "sustain" else battery.soc_min
    pad = table.n_modes
    for start in range(0, n_cls, _CHUNK):
        idx = _padded(class_modes[start:start + _CHUNK], pad)
        sl = slice(start, start + idx.shape[0])
        for c in range(n_cyc):
            met = table.feasible[c][idx].any(axis=1)
            unmet[sl, c] = (~met).sum(axis=1)
            ok = met.all(axis=1)
            follow[sl] &= ok
            best = np.full(idx.shape[0], -np.inf)
            for g in table.lagrangian[c]:
                # Summed in float64: the stored minima may be float32 (rounded down, modes_cache).
                best = np.maximum(best, g[idx].min(axis=1).sum(axis=1, dtype=np.float64))
            lb[sl, c] = np.where(ok, best, np.inf)
            mch = table.max_charge[c][idx].max(axis=1)
            soc_bad[sl] |= _soc_infeasible(mch, soc0, low_end, battery.soc_min, battery.soc_max)
    return ClassBounds(follow, unmet, lb, soc_bad & follow)


def _rotor_gain(inertia: float, before: np.ndarray, after_sq: np.ndarray) -> np.ndarray:
    """``max(½ I (ω_after² - ω_before²), 0)`` [J]; a NaN (free) speed before gains nothing, as in the DP."""
    return np.fmax(0.5 * inertia * (after_sq - before * before), 0.0)


def change_cost_lower_g(model: TransitionCostModel, old_engine_on: np.ndarray, new_engine_on: np.ndarray,
                        before: np.ndarray, after_min: np.ndarray) -> np.ndarray:
    """A lower bound of :meth:`TransitionCostModel.cost_g` over every new speed at least ``after_min`` [g].

    Term by term (each is non-decreasing in the new speeds, so the smallest
    new speeds give a lower bound, and a sum of the terms' minima is at most
    the minimum of their sum): a rotor's gain ``½ I (ω_after² - ω_before²)⁺``
    rises with ``ω_after²``; an engine start's crank gain likewise and its
    friction work ``F(max(ω_after, 0)) - F(ω_from)`` with ``F`` the tabulated
    friction integral, taken here at its smallest value at or above the
    smallest new speed (exact for a rising ``F``); the start fuel and the
    efficiency and price factors are constants.

    Parameters
    ----------
    model : TransitionCostModel
    old_engine_on, new_engine_on : array of bool
        Broadcast against each other and the speeds' leading axes.
    before : array (..., 3) [rad/s]
        The old mode's engine, MG1, MG2 reference speeds (NaN: free).
    after_min : array (..., 3) [rad/s]
        Lower bounds of the new speeds: the engine's ``max(ω, 0)``, the MGs' ``|ω|`` (all >= 0).

    Returns
    -------
    numpy.ndarray [g]
        The broadcast shape of the inputs without their last axis; >= 0.
    """
    i_e, i_g, i_m = model.inertia_kg_m2
    b_e, b_g, b_m = (before[..., r] for r in range(3))
    a_e, a_g, a_m = (after_min[..., r] for r in range(3))
    old_on, new_on = np.asarray(old_engine_on, dtype=bool), np.asarray(new_engine_on, dtype=bool)
    start = new_on & ~old_on
    mg = _rotor_gain(i_g, b_g, a_g * a_g) + _rotor_gain(i_m, b_m, a_m * a_m)
    engine = _rotor_gain(i_e, b_e, a_e * a_e)
    # An engine start cranks from the old engine speed (at rest when it was free).
    crank_from = np.where(np.isfinite(b_e), b_e, 0.0)
    w, table = model.friction_speed_rad_s, model.friction_work_table_j
    rising = np.minimum.accumulate(table[::-1])[::-1]  # smallest friction integral at or above each speed
    f_after = np.minimum(np.interp(a_e, w, table), np.interp(a_e, w, rising))
    friction = np.maximum(f_after - np.interp(np.maximum(crank_from, 0.0), w, table), 0.0)
    crank = _rotor_gain(i_e, crank_from, a_e * a_e) + friction
    eff = model.mg_efficiency
    # As energy_j: a running engine spins itself up (engine work), otherwise the MGs supply the gain.
    supplied = np.where(start, (crank + mg) / eff, np.where(old_on & new_on, mg / eff + engine, (mg + engine) / eff))
    return supplied * model.g_per_j + np.where(start, model.start_fuel_g, 0.0)


def _chosen_mus(lag: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per class, the multipliers of the transition bound as grid positions: lower row (C, J) and fraction (J,).

    The ``J`` points span the plain bound's best multiplier and its two
    neighbours (the window shifted inside the grid at its ends) at
    :data:`_TIGHT_STEP` of a grid step; one point when the grid has one.
    """
    n_mu = lag.shape[0]
    if n_mu == 1:
        return np.zeros((idx.shape[0], 1), dtype=np.int64), np.zeros(1)
    plain = np.stack([g[idx].min(axis=1).sum(axis=1, dtype=np.float64) for g in lag], axis=1)  # (C, n_mu)
    # A class that cannot follow has inf at every multiplier; any row then serves.
    best = np.argmax(np.where(np.isfinite(plain), plain, -np.inf), axis=1)
    width = min(2, n_mu - 1)  # grid steps spanned
    first = np.clip(best - 1, 0, n_mu - 1 - width)
    pos = np.linspace(0.0, width, round(width / _TIGHT_STEP) + 1)
    # Lower row of each point (the last point is the top of the last step) and the fraction above it.
    low = np.minimum(np.floor(pos).astype(np.int64), width - 1)
    return first[:, None] + low[None, :], pos - low


def _stage_costs(lag: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """The transition bound's stage costs at :func:`_chosen_mus`, step-major: (n, C, J, Mp) [g].

    Between two grid multipliers the chord of the stored minima: each
    ``g_m,k(μ) = min_c [fuel_c dt - μ ΔSoC_c]`` is a minimum of functions
    affine in ``μ``, so concave, and lies above its chords (a lower bound
    stays one).  A step a mode cannot meet is inf at every multiplier.
    """
    rows, frac = _chosen_mus(lag, idx)
    lower = lag[rows[:, :, None], idx[:, None, :]]  # (C, J, Mp, n)
    upper = lag[np.minimum(rows + 1, lag.shape[0] - 1)[:, :, None], idx[:, None, :]]
    t = frac[None, :, None, None]
    with np.errstate(invalid="ignore"):  # inf - inf where a mode cannot meet the step: replaced by inf
        chord = np.where(np.isfinite(lower), lower + t * (upper.astype(np.float64) - lower), np.inf)
    return np.ascontiguousarray(np.moveaxis(chord, -1, 0))


def _tight_chunk(table: ModeTable, c: int, idx: np.ndarray, w_out: np.ndarray, model: TransitionCostModel) -> np.ndarray:
    """:func:`transition_bounds` of the padded classes ``idx`` (C, Mp) on cycle ``c``: shape (C,)."""
    assert table.engine_on is not None and table.reference_ratio is not None and table.min_speed is not None  # mode_table
    # Stage costs (n, C, J, Mp) and smallest speeds (n, C, Mp, 3), step-major: one contiguous block per step.
    stage = _stage_costs(table.lagrangian[c], idx)
    speed = np.ascontiguousarray(np.moveaxis(table.min_speed[c][idx], -1, 0), dtype=np.float64)
    on = table.engine_on[idx]
    old_on, new_on = on[:, :, None], on[:, None, :]
    ratio = table.reference_ratio[idx][:, :, None, :]  # (C, Mp [old], 1, 3)
    stay = np.eye(idx.shape[1], dtype=bool)[None]
    value = stage[0]  # (C, J, Mp): the first step pays no change (the DP starts in any mode)
    for k in range(1, stage.shape[0]):
        edge = change_cost_lower_g(model, old_on, new_on, ratio * w_out[k], speed[k][:, None, :, :])  # (C, old, new)
        edge = np.where(stay, 0.0, edge)
        value = stage[k] + (value[:, :, :, None] + edge[:, None, :, :]).min(axis=2)
    return value.min(axis=2).max(axis=1)


def transition_bounds(table: ModeTable, class_modes: list, output_speeds: Sequence[np.ndarray],
                      model: TransitionCostModel) -> np.ndarray:
    """Lower bounds that count the physical cost of every change of mode, per class and cycle [g].

    For one multiplier ``μ``, ``min over mode sequences of Σ_k [g_{m_k,k}(μ)
    + e_k(m_{k-1}, m_k)]`` by a DP over the class's modes, where ``e_k`` is
    :func:`change_cost_lower_g` from the old mode's reference speeds at step
    ``k`` to the new mode's smallest speeds at step ``k`` (0 when the mode
    stays, none before the first step, as the DP books them), maximised over
    the plain bound's best multiplier, its two neighbours and the points a
    quarter of a grid step apart between them (stage costs there: the chords
    of the stored minima, below the minima by concavity).  Each
    multiplier gives a lower bound of the ranked total (docs/screening.md,
    "The transition bound"); the fixed shift cost is not in that total and
    is left out.

    Parameters
    ----------
    table : ModeTable
    class_modes : list of sequence of int
        Mode indices of each class.
    output_speeds : sequence of numpy.ndarray [rad/s]
        Output-shaft speed of every step, one array per cycle of the table.
    model : TransitionCostModel
        The DP's transition costs (of the powertrain of the summaries).

    Returns
    -------
    numpy.ndarray (n_classes, n_cycles) [g]
        inf where a class cannot follow a cycle.
    """
    n_cls, n_cyc = len(class_modes), len(table.feasible)
    out = np.full((n_cls, n_cyc), np.inf)
    pad = table.n_modes
    n_steps = max((len(w) for w in output_speeds), default=1)
    start = 0
    while start < n_cls:
        # As many classes as keep the stage array (n, C, J, Mp) and a step's edges (C, J, Mp, Mp) within the budget.
        size, width = 1, len(class_modes[start])
        while start + size < n_cls:
            wider = max(width, len(class_modes[start + size]))
            if (size + 1) * _TIGHT_MUS * wider * (n_steps + wider) > _TIGHT_BUDGET:
                break
            size, width = size + 1, wider
        idx = _padded(class_modes[start:start + size], pad)
        for c in range(n_cyc):
            out[start:start + size, c] = _tight_chunk(table, c, idx, np.asarray(output_speeds[c], dtype=float), model)
        start += size
    return out
