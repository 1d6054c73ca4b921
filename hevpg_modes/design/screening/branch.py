"""One certified branch and bound over the design classes of one or many variants of a space.

A **variant** is one screened space with one powertrain: its designs, the
per-mode summaries, the class bounds and the DP task arguments
(:func:`prepare_variant`).  The plain screening has one variant; sizing
(:mod:`hevpg_modes.design.sizing`) has one per ratio set, final drive and machine
scale.  :func:`branch_and_bound` orders the (variant, class) pairs of every
variant together by increasing bound and DPs them, a few in flight at a
time, while the bound does not exceed the k-th best DP total found so far
over all variants: each bound is a lower bound of its own pair's DP total,
so a pair that is not evaluated cannot be in the top k of the union.  With
one variant the order is that of the screening before sizing existed.

With the DP's physical transition costs on, a pair's plain bound is
tightened (:func:`~hevpg_modes.design.screening.bound.transition_bounds`,
which also counts the cost of every change of mode) before it is DP-ed, a
chunk of pairs at a time in the order of their plain bounds, and only those
whose plain bound does not already exceed the k-th best: the tight bound is
put back in the queue and prunes the pair when it exceeds the k-th best.
"""

from __future__ import annotations

import heapq
import os
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from hevpg_modes.base.request_size import check_screen_modes_size
from hevpg_modes.design.objective import OBJECTIVE_COLUMN, Objective
from hevpg_modes.design.screening.bound import (
    ClassBounds,
    ModeTable,
    class_bounds,
    grouped_table,
    mode_table,
    transition_bounds,
)
from hevpg_modes.design.screening.mode_store import KeyStore, ModeStore, open_mode_store, summarise_and_store
from hevpg_modes.design.screening.modes_cache import key_relations, mode_cost
from hevpg_modes.design.screening.runner import Pending, Runner
from hevpg_modes.design.screening.space import DesignSpace, ScreenSpec, build_space
from hevpg_modes.design.screening.tasks import class_id, dp_design
from hevpg_modes.energy.control_grid import resolve_grid
from hevpg_modes.energy.dp.options import DPOptions
from hevpg_modes.energy.operating_modes import step_demand
from hevpg_modes.energy.transition_costs import TransitionCostModel
from hevpg_modes.gears.state_keys import component_inertias

if TYPE_CHECKING:  # the types only
    from hevpg_modes.components.params import Powertrain
    from hevpg_modes.cycles.drive_cycle import DriveCycle
    from hevpg_modes.design.screening.result import ResultStore

__all__ = ["KEY_CHUNK", "Variant", "prepare_variant", "branch_and_bound", "shortfall_fill", "scored"]

#: Column-space keys per task of the exact algebra.
KEY_CHUNK = 24
#: At most this many modes per summary task (bounds the size of a result).
_MODE_CHUNK = 64
#: Relative tolerance of the pruning test (rounding of sums of ~1000 terms).
_PRUNE_RTOL = 1e-9
#: Pairs whose transition bound is computed together (one vectorised call per variant).
_TIGHT_CHUNK = 64
#: Batches this many times larger once the pairs left are kept by the floor alone (an exact rank): each of
#: them is DP-ed whatever the results so far, so a batch needs no certificate between its DPs, and larger
#: batches keep the workers busy (fewer waits for a batch's slowest DP).
_FLOOR_BATCH = 8


def scored(r: dict, objective: Objective, names: Sequence[str], n_clutches: int, n_failed: int = 0) -> dict:
    """A DP result with its weighted fuel (``weighted_g``) and objective value (``objective_g``) [g].

    Parameters
    ----------
    r : dict
        :func:`~hevpg_modes.design.screening.tasks.dp_design` result.
    objective : Objective
    names : sequence of str
        Cycle names.
    n_clutches : int
        Clutches of the design.
    n_failed : int
        Failed performance requirements (counted when they are a penalty).

    Returns
    -------
    dict
        A copy of ``r`` with the two values (None when a cycle has no total).
    """
    out = dict(r)
    out["weighted_g"] = objective.fuel(r["fuel_g_by_cycle"], names)
    out[OBJECTIVE_COLUMN] = objective.value(r["fuel_g_by_cycle"], names, n_clutches, n_failed)
    return out


def _mode_chunks(modes: dict, grid, n_chunks: int) -> list:
    """Relation keys in chunks of about equal evaluation cost, the most expensive first (load balance)."""

    g = resolve_grid(grid)
    cost = {rk: mode_cost(m, g) for rk, m in modes.items()}
    order = sorted(modes, key=lambda rk: (-cost[rk], rk))
    target = max(sum(cost.values()) / max(n_chunks, 1), 1)
    chunks, cur, acc = [], [], 0
    for rk in order:
        cur.append(rk)
        acc += cost[rk]
        if acc >= target or len(cur) >= _MODE_CHUNK:
            chunks.append(cur)
            cur, acc = [], 0
    if cur:
        chunks.append(cur)
    return chunks


def _summaries(space, cycles, grid, soc_final, powertrain, runner, store, n_workers, shared, label, key_chunk,
               mode_store=None):
    """Column-space key -> modes and summaries (from ``store`` when it has them).

    Two tasks: the modes of each key (exact algebra, in chunks of keys), then
    the summaries of each distinct mode once for the whole space (in chunks
    of about equal cost): a mode shared by keys of different chunks or
    layouts is evaluated once, and a mode already in ``shared`` (summaries
    of the same powertrain and cycles from another variant) or in
    ``mode_store`` (the persistent cache, :mod:`~hevpg_modes.design.screening.mode_store`)
    not at all; the workers save what they compute to ``mode_store``.
    """

    e = space.spec.enumeration
    inertias = component_inertias(e.final_drive)
    keys = space.distinct_keys()
    per_key = _stored_summaries(store.load_modes(), mode_store) if store is not None else None
    if per_key is not None and set(per_key) == set(keys):
        for rows in per_key.values():
            for rk, _on, _mt, s in rows:
                shared.setdefault(rk, s)
        return per_key
    rows_of, found = _key_modes(keys, inertias, e.max_dof, runner, label, key_chunk,
                                KeyStore(mode_store.root, inertias, e.max_dof) if mode_store is not None else None)
    # Before any summary is computed or read: the space and the summaries of all its modes must fit.
    check_screen_modes_size(space.n_designs, len(found), sum(c.n_steps for c in cycles),
                            f"{e.n_pgs} PG(s), {e.links} link(s), at most {space.spec.max_clutches} clutches")
    modes = {rk: m for rk, m in found.items() if rk not in shared}
    if mode_store is not None and modes:
        cached = mode_store.load(modes)
        shared.update(cached)
        modes = {rk: m for rk, m in modes.items() if rk not in cached}
    mode_chunks = _mode_chunks(modes, grid, 16 * max(n_workers, 1))
    tasks = [([modes[rk] for rk in ch], ch, cycles, grid, soc_final, powertrain, mode_store) for ch in mode_chunks]
    for ch, res in zip(mode_chunks, runner.map(summarise_and_store, tasks, f"modes{label}")):
        shared.update(zip(ch, res))
    if mode_store is not None:
        mode_store.evaluated += len(modes)
    per_key = {k: [(rk, on, mt, shared[rk]) for rk, on, mt in rows_of[k]] for k in keys}
    if store is not None:
        # With the mode cache on, the summaries are in it already: the checkpoint keeps the keys'
        # modes only (a 3-PG part's summaries are 4.6 GB, and every part would hold its own copy).
        store.save_modes(per_key if mode_store is None else
                         {k: [(rk, on, mt, None) for rk, on, mt, _ in rows] for k, rows in per_key.items()})
    return per_key


def _key_modes(keys, inertias, max_dof, runner, label, key_chunk, key_store) -> tuple[dict, dict]:
    """(key -> its ``(relation key, engine_on, mode_type)`` rows, relation key -> mode): from the key cache
    where it has them, the others by the exact algebra on the runner (and saved to the cache)."""
    known = key_store.load(keys) if key_store is not None else {}
    if known:
        runner.note(f"keys: {len(known):,} of {len(keys):,} column-space keys' modes from the mode cache")
    todo = [k for k in keys if k not in known]
    chunks = [todo[i:i + key_chunk] for i in range(0, len(todo), key_chunk)]
    rel = runner.map(key_relations, [(ch, inertias, max_dof) for ch in chunks], f"keys{label}") if chunks else []
    rows_of = {k: rows for k, (rows, _) in known.items()}
    found: dict = {}
    for _, ms in known.values():
        found.update(ms)
    for ch, (per, ms) in zip(chunks, rel):
        rows_of.update(zip(ch, per))
        found.update(ms)
    if key_store is not None:
        key_store.save(todo, [rows_of[k] for k in todo], found)
    return rows_of, found


def _stored_summaries(per_key: dict | None, mode_store) -> dict | None:
    """A checkpoint's key -> modes with every summary in place: those it left to the mode cache read from it.

    None when there is no checkpoint, or it needs the cache and the cache (off, cleared) lacks a
    summary: the phase is then computed again.
    """
    if per_key is None:
        return None
    missing = {rk for rows in per_key.values() for rk, _on, _mt, s in rows if s is None}
    if not missing:
        return per_key
    cached = mode_store.load(missing) if mode_store is not None else {}
    if len(cached) < len(missing):
        return None
    return {k: [(rk, on, mt, cached[rk] if s is None else s) for rk, on, mt, s in rows] for k, rows in per_key.items()}


@dataclass
class Variant:
    """One screened space with one powertrain, ready for the branch and bound.

    Attributes
    ----------
    spec : ScreenSpec
    powertrain : Powertrain
    space : DesignSpace
    table : ModeTable
    class_modes : list of list of int
    bounds : ClassBounds
    weighted_lb : numpy.ndarray [g]
        Weighted lower bound of each class (raised in place where the
        branch and bound computed its transition bound).
    order : list of int
        Classes that can follow and meet the SoC condition, by increasing bound.
    task_args : tuple
        Arguments of :func:`~hevpg_modes.design.screening.tasks.dp_design` after the design.
    store : ResultStore or None
    done : dict
        Class id -> DP result (loaded from the store, then every DP of this run).
    weights : numpy.ndarray or None
        Cycle weights of the objective (what :attr:`weighted_lb` sums).
    transition_model : TransitionCostModel or None
        The DP's physical transition costs (None: off, nothing to tighten).
    output_speeds : list of numpy.ndarray [rad/s]
        Output speed of every step of each cycle (the reference speeds of a change).
    tightened : numpy.ndarray of bool or None
        Classes whose bound already counts the transition costs.
    groups : numpy.ndarray of int
        The group of each class for ``top_per_group``: its number of clutches.
    key_modes : dict
        Column-space key -> the indices of its modes in :attr:`table`.
    """

    spec: ScreenSpec
    powertrain: Powertrain
    space: DesignSpace
    table: ModeTable
    class_modes: list
    bounds: ClassBounds
    weighted_lb: np.ndarray
    order: list
    task_args: tuple
    store: ResultStore | None = None
    done: dict = field(default_factory=dict)
    weights: np.ndarray | None = None
    transition_model: TransitionCostModel | None = None
    output_speeds: list = field(default_factory=list)
    tightened: np.ndarray | None = None
    groups: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    key_modes: dict = field(default_factory=dict)

    def needs_tightening(self, i: int) -> bool:
        """Class ``i``'s bound can still be tightened by the transition costs.

        Parameters
        ----------
        i : int

        Returns
        -------
        bool
        """
        return self.transition_model is not None and self.tightened is not None and not self.tightened[i]

    def tighten(self, classes: Sequence[int]) -> None:
        """Raise the bounds of ``classes`` to their transition bounds (per cycle, the larger of the two), in place.

        Parameters
        ----------
        classes : sequence of int
        """
        assert self.transition_model is not None and self.tightened is not None and self.weights is not None
        idx = np.asarray(classes, dtype=np.int64)
        tight = transition_bounds(self.table, [self.class_modes[i] for i in idx], self.output_speeds,
                                  self.transition_model)
        before = self.bounds.lower_bound[idx]
        lb = np.maximum(before, tight)
        self.bounds.lower_bound[idx] = lb
        # The weighted bound rises by the weighted rise (a cycle of weight 0, or an inf bound, adds nothing).
        rise = np.where((self.weights > 0) & np.isfinite(before), lb - before, 0.0)
        self.weighted_lb[idx] += rise @ self.weights
        self.tightened[idx] = True


def prepare_variant(spec: ScreenSpec, cycles: Sequence[DriveCycle], objective: Objective, options: DPOptions,
                    powertrain: Powertrain, runner: Runner, store: ResultStore | None, n_workers: int,
                    shared: dict | None = None, final_drive: str | float | None = None, label: str = "",
                    key_chunk: int = KEY_CHUNK, mode_cache: str | os.PathLike[str] | ModeStore | None = None,
                    space: DesignSpace | None = None) -> Variant:
    """Space, per-mode summaries and class bounds of one variant.

    Parameters
    ----------
    spec : ScreenSpec
    cycles : list of DriveCycle
    objective : Objective
        What is ranked; its bound per class is the weighted Lagrangian bound
        plus the class's clutch cost.
    options : DPOptions
        The DP's options; the bounds use its grid and final-SoC condition and
        leave the transition costs out (still lower bounds, since they are >= 0);
        with physical transition costs :func:`branch_and_bound` tightens them
        where it needs to (:meth:`Variant.tighten`).
    powertrain : Powertrain
    runner : Runner
    store : ResultStore or None
        Resume files of this variant.
    n_workers : int
        Number of workers (sizes the mode chunks).
    shared : dict, optional
        Relation key -> summaries already computed with this powertrain and
        these cycles (filled in; shared between variants).
    final_drive : str, optional
        Final-drive ratio of the topologies the DP builds (None: the bundled vehicle's).
    label : str
        Appended to the progress-bar labels.
    key_chunk : int
        Column-space keys per task of the exact algebra.
    mode_cache : str, path-like or ModeStore, optional
        The persistent mode cache (:func:`~hevpg_modes.design.screening.mode_store.open_mode_store`:
        ``"on"``, a folder; None or ``"off"``: none): modes it holds are not
        computed, the others are saved to it.
    space : DesignSpace, optional
        The space of ``spec`` when the caller has built it already (the
        screening builds it on the executor, with progress and checkpoints);
        default: :func:`~hevpg_modes.design.screening.space.build_space` here.

    Returns
    -------
    Variant
    """
    space = build_space(spec) if space is None else space
    shared = {} if shared is None else shared
    soc_final = options.soc_final
    mode_store = (mode_cache if isinstance(mode_cache, ModeStore)
                  else open_mode_store(mode_cache, cycles, options.grid_name, soc_final, powertrain))
    per_key = _summaries(space, cycles, options.grid_name, soc_final, powertrain, runner, store, n_workers, shared,
                         label, key_chunk, mode_store)
    table, key_modes = mode_table(per_key)
    class_modes = [sorted({m for k in c.keys for m in key_modes[k]}) for c in space.classes]
    # The same bounds over the classes' keys (fewer rows than their modes: bound.grouped_table).
    key_row = {k: j for j, k in enumerate(key_modes)}
    bounds = class_bounds(grouped_table(table, list(key_modes.values())),
                          [sorted({key_row[k] for k in c.keys}) for c in space.classes],
                          powertrain.battery, float(powertrain.initial_soc), soc_final)
    # A cycle of weight 0 counts for nothing, also where its bound is inf (0 * inf would be nan).
    w = np.asarray(objective.cycle_weights(len(cycles)))
    n_clutches = np.array([len(c.representative.clutches) for c in space.classes])
    weighted_lb = np.where(w > 0, bounds.lower_bound, 0.0) @ w + objective.design_cost_g(n_clutches)
    ok = bounds.followable & ~bounds.soc_infeasible
    order = [int(i) for i in np.lexsort((np.arange(len(space.classes)), weighted_lb)) if ok[i]]
    task_args = (spec.enumeration.ratios, cycles, options, powertrain, final_drive)
    done = store.load_results() if store is not None else {}
    model = TransitionCostModel.of(powertrain) if options.transition_costs == "physical" else None
    speeds = [step_demand(c, powertrain).output_speed_rad_s for c in cycles] if model is not None else []
    return Variant(spec, powertrain, space, table, class_modes, bounds, weighted_lb, order, task_args, store, done,
                   w, model, speeds, np.zeros(len(space.classes), dtype=bool), n_clutches, key_modes)


def _submit(variants, batch, runner, desc="DP") -> tuple[list, Pending | None]:
    """Hand the DPs of the (variant, class) pairs of ``batch`` not yet done to the runner: (those pairs, pending)."""
    todo = [(v, i) for v, i in batch if class_id(variants[v].space.classes[i].keys) not in variants[v].done]
    if not todo:
        return todo, None
    tasks = [(variants[v].space.classes[i].representative,) + variants[v].task_args for v, i in todo]
    return todo, runner.submit(dp_design, tasks, desc)


def _store(variants, todo, pending, runner) -> None:
    """Wait for :func:`_submit`'s DPs; keep their results in each variant and its store."""
    if pending is None:
        return
    for (v, i), r in zip(todo, runner.collect(pending)):
        var = variants[v]
        cid = class_id(var.space.classes[i].keys)
        var.done[cid] = r
        if var.store is not None:
            var.store.append_result(cid, r)


def _evaluate(variants, batch, runner, desc="DP") -> None:
    """DP the (variant, class) pairs of ``batch`` not yet done (results kept in each variant and its store)."""
    todo, pending = _submit(variants, batch, runner, desc)
    _store(variants, todo, pending, runner)


def _result(var, i, objective, names, n_failed: int = 0) -> dict:
    cls = var.space.classes[i]
    return scored(var.done[class_id(cls.keys)], objective, names, len(cls.representative.clutches), n_failed)


def _tighten_next(variants, items, start, cutoff_of, stop, queue) -> int:
    """Tighten the next untightened pairs in plain-bound order (up to a chunk), queue them with their new bounds.

    Only pairs whose bound is at most their cutoff (``cutoff_of(v, i)``; the
    others are pruned when they reach the queue's head) and the scan ends at
    a bound above ``stop`` (every cutoff).  Their plain entries stay in
    ``queue`` (dropped when they come to its head); returns the new start of
    the untightened pairs in ``items``.  The queue's head is the first of
    them, so it is always among those tightened.
    """
    chunk: dict[int, list[int]] = {}
    n = 0
    pos = start
    while pos < len(items) and n < _TIGHT_CHUNK:
        lb, v, i = items[pos]
        if lb > stop and n:
            break
        if variants[v].needs_tightening(i) and (lb <= cutoff_of(v, i) or not n):
            chunk.setdefault(v, []).append(i)
            n += 1
        pos += 1
    for v, classes in chunk.items():
        variants[v].tighten(classes)
        for i in classes:
            heapq.heappush(queue, (float(variants[v].weighted_lb[i]), v, i, True))
    return pos


def _kth(values: list, k: int) -> float:
    """The k-th smallest of ``values`` (inf when there are fewer)."""
    return sorted(values)[k - 1] if k > 0 and len(values) >= k else np.inf


class _Cutoffs:
    """The largest bound a pair may have and still be DP-ed, from the results so far: ``cutoffs(v, i)``.

    The overall k-th best (or the floor); with groups, the larger of it and
    the group's ``top_per_group``-th best (inf while the group has fewer).
    ``stop``: the largest cutoff of any pair (every pair above it is pruned).
    """

    def __init__(self, variants, best, best_of, top, top_per_group, floor, groups) -> None:
        self.variants = variants
        self.overall = max(_kth(best, top), floor) * (1 + _PRUNE_RTOL) + 1e-9
        self.of_group = {g: max(self.overall, _kth(best_of.get(g, []), top_per_group) * (1 + _PRUNE_RTOL) + 1e-9)
                         for g in groups}
        self.stop = max([self.overall, *self.of_group.values()])

    def __call__(self, v: int, i: int) -> float:
        if not self.of_group:
            return self.overall
        return self.of_group[int(self.variants[v].groups[i])]


def branch_and_bound(variants: Sequence[Variant], top: int, runner: Runner, n_batch: int, objective: Objective,
                     names: Sequence[str], floor: float = -np.inf, admit: Callable[[int, int], list | None] | None = None,
                     top_per_group: int = 0, floor_budget: int | None = None,
                     prior_best: Sequence[float] = ()) -> tuple[list[dict], list[dict]]:
    """DPs by increasing bound over every variant while the bound can beat the k-th best total (or ``floor``).

    Parameters
    ----------
    variants : list of Variant
    top : int
        k.
    runner : Runner
    n_batch : int
        Twice the workers: ``n_batch // 2 + 1`` DPs are in flight (one more
        than the workers), and pairs only the ``floor`` keeps are handed out
        up to ``_FLOOR_BATCH * n_batch`` at a time.
    objective : Objective
        What is ranked (and whether failed requirements reject or cost).
    names : list of str
        Cycle names.
    floor : float [g]
        Keep evaluating every pair whose bound is below it (a preset's total
        with ``rank_presets``: its rank is then exact).
    admit : callable, optional
        ``admit(v, i)`` -> None when the pair may count, or the failed
        requirements (a list): with requirements as constraints such a pair
        is not DP-evaluated and does not count for the k-th best; with a
        penalty it is evaluated and its objective pays for each one.
    top_per_group : int
        Also certify the best ``top_per_group`` of each group (designs with
        the same number of clutches): a pair is pruned only when its bound
        exceeds both the k-th best overall and the ``top_per_group``-th best
        of its group (0: the overall top k only).
    floor_budget : int, optional
        At most this many new DPs for pairs that only the ``floor`` keeps (their
        bound is above every top-k and group certificate); past it such a pair
        is left unevaluated unless its result is on file (None: no limit).  The
        top k and the group bests are certified either way; a preset's rank is
        then an interval (:func:`~hevpg_modes.design.screening.references.locate_presets`).
    prior_best : sequence of float
        Objective values of DP-evaluated designs of the same space that are in
        none of ``variants`` (finished parts of a space screened in parts):
        they count for the overall k-th best, so the pruning starts where the
        other parts left it.  The k-th best of the whole space is at most that
        of any subset of its classes, so the merged top k stays certified; the
        rows of this run that the prior values pruned past are left
        uncertified (:func:`~hevpg_modes.design.screening.result.mark_certificates`).

    Returns
    -------
    results : list of dict
        Per variant: class index -> DP result with ``weighted_g`` and ``objective_g``.
    rejected : list of dict
        Per variant: class index -> what ``admit`` returned (also the penalised pairs).
    """
    search = _Search(variants, top, n_batch, objective, floor, admit, top_per_group, floor_budget, prior_best)
    # A window of DPs in flight, collected oldest first: each new pair is chosen (and its transition bound
    # computed, here) by the results collected so far while the workers run the others, so they do not wait for
    # a batch's slowest DP, and the DPs run do not depend on which worker finishes first.  n_batch is twice the
    # workers: a window one wider than the workers keeps them busy while the oldest is collected.
    width = n_batch // 2 + 1
    window: deque = deque()
    in_flight = 0
    while True:
        while in_flight < width:
            # One pair past the results so far (and any the floor alone keeps, DP-ed whatever the results).
            batch = search.next_batch()
            if not batch:
                break
            window.append((batch, _submit(variants, batch, runner)))
            in_flight += len(batch)
        if not window:
            return search.results, search.rejected
        batch, (todo, pending) = window.popleft()
        in_flight -= len(batch)
        _store(variants, todo, pending, runner)
        search.record(batch, names)


class _Search:
    """The state of :func:`branch_and_bound`: the queue of (bound, variant, class, tight) and the results so far."""

    def __init__(self, variants, top, n_batch, objective, floor, admit, top_per_group, floor_budget, prior_best):
        self.variants, self.top, self.n_batch, self.objective = variants, top, n_batch, objective
        self.floor, self.admit, self.top_per_group, self.floor_budget = floor, admit, top_per_group, floor_budget
        self.items = sorted((float(var.weighted_lb[i]), v, i) for v, var in enumerate(variants) for i in var.order)
        # Sorted, so already a heap.  A pair whose bound can still be tightened goes back in with its transition
        # bound before it may be DP-ed (and then pruned or not).
        self.queue = [(lb, v, i, not variants[v].needs_tightening(i)) for lb, v, i in self.items]
        self.results: list[dict] = [{} for _ in variants]
        self.rejected: list[dict] = [{} for _ in variants]
        self.best: list = [float(b) for b in prior_best]
        self.best_of: dict[int, list] = {}  # group -> objective values found
        self.next_plain = 0  # items before it are tightened or need not be
        self.all_groups = {int(variants[v].groups[i]) for _, v, i in self.items} if top_per_group else set()
        self.floor_dps = 0  # new DPs spent on pairs only the floor keeps

    def cutoffs(self, floor: float) -> _Cutoffs:
        return _Cutoffs(self.variants, self.best, self.best_of, self.top, self.top_per_group, floor, self.all_groups)

    def next_batch(self) -> list[tuple[int, int]]:
        """The next pair to DP by increasing bound, past those the results so far prune; then those the floor alone keeps.

        The floor's pairs are DP-ed whatever the results, up to ``_FLOOR_BATCH * n_batch`` pairs in all; empty: none
        is left.
        """
        have = self.n_batch - 1  # counted as handed out already: one plain pair at a time
        variants, queue = self.variants, self.queue
        cutoff_of = self.cutoffs(self.floor)
        # What the certificates alone would DP: a pair past them is kept by the floor alone (and counted
        # against its budget).  The certificates only tighten, so such a pair stays so until it is DP-ed.
        without_floor = None if self.floor == -np.inf else self.cutoffs(-np.inf)
        stop = cutoff_of.stop
        batch: list[tuple[int, int]] = []
        while queue and have + len(batch) < self.n_batch * _FLOOR_BATCH:
            lb, v, i, tight = queue[0]
            if lb > stop:
                queue.clear()
                break
            if lb > cutoff_of(v, i):
                heapq.heappop(queue)  # pruned: its bound already exceeds every certificate it could enter
                continue
            floor_only = without_floor is not None and lb > without_floor(v, i)
            if have + len(batch) >= self.n_batch and not floor_only:
                break  # past a plain batch, only pairs the floor alone keeps (DP-ed whatever the results)
            if not tight:
                if variants[v].needs_tightening(i):
                    self.next_plain = _tighten_next(variants, self.items, self.next_plain, cutoff_of, stop, queue)
                    if variants[v].needs_tightening(i):  # not reached by the scan (cannot happen): on its own
                        variants[v].tighten([i])
                        heapq.heappush(queue, (float(variants[v].weighted_lb[i]), v, i, True))
                else:
                    heapq.heappop(queue)  # the plain entry of a pair tightened already
                continue
            heapq.heappop(queue)
            if floor_only and self.floor_budget is not None:
                if class_id(variants[v].space.classes[i].keys) not in variants[v].done:
                    if self.floor_dps >= self.floor_budget:
                        continue  # past the budget: left unevaluated (the rank becomes an interval)
                    self.floor_dps += 1
            failed = self.admit(v, i) if self.admit is not None else None
            if failed is not None:
                self.rejected[v][i] = failed
                if self.objective.requirements_are_constraints:
                    continue
            batch.append((v, i))
        return batch

    def record(self, batch: list[tuple[int, int]], names: Sequence[str]) -> None:
        """The DP results of ``batch`` scored, and counted for the k-th best and the group bests."""
        for v, i in batch:
            r = self.results[v][i] = _result(self.variants[v], i, self.objective, names,
                                             len(self.rejected[v].get(i) or ()))
            if r["status"] == "ok" and r[OBJECTIVE_COLUMN] is not None:
                self.best.append(r[OBJECTIVE_COLUMN])
                self.best_of.setdefault(int(self.variants[v].groups[i]), []).append(r[OBJECTIVE_COLUMN])


def shortfall_fill(variants: Sequence[Variant], results: Sequence[dict], top: int, runner: Runner, objective: Objective,
                   names: Sequence[str], known: int = 0) -> None:
    """When fewer than ``top`` pairs can follow: DP the ones falling short least (by unmet seconds), in place.

    Parameters
    ----------
    variants : list of Variant
    results : list of dict
        :func:`branch_and_bound` results (updated).
    top : int
    runner : Runner
    objective : Objective
    names : list of str
    known : int
        ``ok`` designs found elsewhere (``prior_best`` of :func:`branch_and_bound`): they count towards ``top``.
    """
    n_ok = known + sum(1 for res in results for r in res.values() if r["status"] == "ok")
    if n_ok >= top:
        return
    short = []
    for v, var in enumerate(variants):
        unmet = var.bounds.unmet_steps.sum(axis=1)
        short += [(int(unmet[i]), v, int(i)) for i in np.flatnonzero(~var.bounds.followable)]
    chosen = [(v, i) for _, v, i in sorted(short)[: top - n_ok]]
    _evaluate(variants, chosen, runner)
    for v, i in chosen:
        results[v][i] = _result(variants[v], i, objective, names)
