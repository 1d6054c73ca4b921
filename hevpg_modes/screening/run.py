"""``screen``: the certified branch-and-bound over every design class of a space.

1. The space (:func:`~hevpg_modes.screening.space.build_space`): designs and
   their classes.
2. The distinct column-space keys, in chunks, on the executor: their modes
   and per-mode summaries (:func:`~hevpg_modes.screening.modes_cache.summarise_keys`).
3. All classes at once: followability, SoC feasibility, lower bounds
   (:func:`~hevpg_modes.screening.bound.class_bounds`).
4. DPs (:func:`dp_design`, ``run_dp`` on the class's first member) in order of
   increasing bound, in batches, only while the bound does not exceed the
   current k-th best total: the top k equal those of a DP of every design.

Every task is a pure function of picklable data, so any
:class:`concurrent.futures.Executor` runs it (a process pool, or a Dask
``Client.get_executor()``).
"""

from __future__ import annotations

import hashlib
import time
from concurrent.futures import Executor

import numpy as np

from ..errors import DPOptionError, InfeasibleCycleError
from ..run_control import make_pool, stop_pool
from .bound import class_bounds, mode_table
from .modes_cache import key_relations, mode_cost, summarise_modes
from .references import add_savings, fewer_gear_reference, locate_presets, preset_tasks
from .result import ScreenResult, build_rows
from .space import ScreenSpec, build_space

__all__ = ["screen", "dp_design", "dp_topology", "class_id"]

_KEY_CHUNK = 24
#: At most this many modes per summary task (bounds the size of a result).
_MODE_CHUNK = 64
#: Relative tolerance of the pruning test (rounding of sums of ~1000 terms).
_PRUNE_RTOL = 1e-9


def class_id(keys) -> str:
    """Stable identifier of a design class (hash of its sorted column-space keys).

    Parameters
    ----------
    keys : tuple

    Returns
    -------
    str
    """
    return hashlib.sha1(repr(keys).encode()).hexdigest()[:16]


def dp_design(design, ratios, cycles, grid, soc_final, shift_cost_g, powertrain=None) -> dict:
    """Worker task: ``run_dp`` of one design on every cycle, never raising for infeasibility.

    Parameters
    ----------
    design : DesignRecord
    ratios : tuple of (int, int)
    cycles : sequence of DriveCycle
    grid : str
    soc_final : {"sustain", "free"}
    shift_cost_g : float [g]
    powertrain : Powertrain, optional

    Returns
    -------
    dict
        As :func:`dp_topology`.
    """
    return dp_topology(design.to_topology(ratios), cycles, grid, soc_final, shift_cost_g, powertrain)


def dp_topology(topo, cycles, grid, soc_final, shift_cost_g, powertrain=None) -> dict:
    """Worker task: ``run_dp`` of one topology on every cycle, never raising for infeasibility.

    Parameters
    ----------
    topo : Topology
    cycles : sequence of DriveCycle
    grid : str
    soc_final : {"sustain", "free"}
    shift_cost_g : float [g]
    powertrain : Powertrain, optional

    Returns
    -------
    dict
        ``status`` (``ok``, ``shortfall``, ``infeasible``), ``fuel_g_by_cycle``,
        ``shortfall_s``, ``max_shortfall_nm``, ``missed_wheel_energy_kj``,
        ``time_per_mode_type_s`` and ``reason``.
    """
    from ..dp import run_dp

    out = {"status": "ok", "fuel_g_by_cycle": {}, "shortfall_s": 0.0, "max_shortfall_nm": 0.0,
           "missed_wheel_energy_kj": 0.0, "time_per_mode_type_s": {}, "reason": ""}
    for cycle in cycles:
        try:
            res = run_dp(topo, cycle, powertrain, soc_final, grid, shift_cost_g=shift_cost_g)
        except InfeasibleCycleError as exc:
            out.update(status="infeasible", reason=str(exc))
            out["fuel_g_by_cycle"][cycle.name] = None
            continue
        t = res.totals
        out["fuel_g_by_cycle"][cycle.name] = float(t["total_fuel_g"])
        dt = float(cycle.dt_s)
        out["shortfall_s"] += t["shortfall_steps"] * dt
        out["max_shortfall_nm"] = max(out["max_shortfall_nm"], t["max_shortfall_nm"])
        out["missed_wheel_energy_kj"] += t["missed_wheel_energy_kj"]
        gap = t.get("optimality_gap_pct")
        if gap is not None:
            out["gap_pct"] = max(out.get("gap_pct", 0.0), float(gap))
        for k, v in t["time_per_mode_type_s"].items():
            out["time_per_mode_type_s"][k] = out["time_per_mode_type_s"].get(k, 0.0) + v
    if out["status"] == "ok" and out["shortfall_s"] > 0:
        out["status"] = "shortfall"
    return out


def _load_cycles(cycles):
    from ..cycles import DriveCycle, load_cycle

    if isinstance(cycles, (str, DriveCycle)):
        cycles = [cycles]
    return [c if isinstance(c, DriveCycle) else load_cycle(c) for c in cycles]


def _check(spec, cycles, weights, top, soc_final, shift_cost_g, powertrain):
    from ..components.battery import EnergyCountingBattery

    if soc_final not in ("sustain", "free"):
        raise DPOptionError(f"screen: soc_final must be 'sustain' or 'free', got {soc_final!r}")
    if not isinstance(spec, ScreenSpec):
        raise DPOptionError("screen: spec must be a ScreenSpec (make_screen_spec)")
    if isinstance(top, bool) or not isinstance(top, int) or top < 1:
        raise DPOptionError(f"screen: top must be a positive integer, got {top!r}")
    if not (shift_cost_g >= 0 and np.isfinite(shift_cost_g)):
        raise DPOptionError(f"screen: shift_cost_g must be a finite number >= 0, got {shift_cost_g!r}")
    if type(powertrain.battery) is not EnergyCountingBattery:
        raise DPOptionError("screen: the certificate needs the energy-counting battery (SoC-independent SoC change)")
    if weights is None:
        weights = [1.0 / len(cycles)] * len(cycles) if len(cycles) > 1 else [1.0]
    weights = [float(w) for w in weights]
    if len(weights) != len(cycles) or any(not (w >= 0) for w in weights) or sum(weights) <= 0:
        raise DPOptionError(f"screen: give one weight >= 0 per cycle ({len(cycles)}), got {weights!r}")
    return weights


class _Runner:
    """Runs tasks on the executor (or in this process) and reports progress."""

    def __init__(self, executor, progress):
        self.executor, self.progress = executor, progress

    def map(self, fn, tasks, desc):
        from tqdm import tqdm

        bar = tqdm(total=len(tasks), desc=desc, disable=not self.progress, leave=False)
        try:
            if self.executor is None:
                out = []
                for t in tasks:
                    out.append(fn(*t))
                    bar.update()
                return out
            futures = [self.executor.submit(fn, *t) for t in tasks]
            out = []
            for f in futures:
                out.append(f.result())
                bar.update()
            return out
        finally:
            bar.close()


def _mode_chunks(modes: dict, grid, n_chunks: int) -> list:
    """Relation keys in chunks of about equal evaluation cost, the most expensive first (load balance)."""
    from ..control_grid import resolve_grid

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


def _summaries(space, cycles, grid, soc_final, powertrain, runner, store, n_workers):
    """Column-space key -> modes and summaries (from ``store`` when it has them).

    Two tasks: the modes of each key (exact algebra, in chunks of keys), then
    the summaries of each distinct mode once for the whole space (in chunks
    of about equal cost): a mode shared by keys of different chunks or
    layouts is evaluated once.
    """
    e = space.spec.enumeration
    from ..state_keys import component_inertias

    inertias = component_inertias(e.final_drive)
    keys = space.distinct_keys()
    per_key = store.load_modes() if store is not None else None
    if per_key is not None and set(per_key) == set(keys):
        return per_key
    chunks = [keys[i:i + _KEY_CHUNK] for i in range(0, len(keys), _KEY_CHUNK)]
    rel = runner.map(key_relations, [(ch, inertias, e.max_dof) for ch in chunks], "keys")
    modes: dict = {}
    for _, found in rel:
        for rk, m in found.items():
            modes.setdefault(rk, m)
    mode_chunks = _mode_chunks(modes, grid, 16 * max(n_workers, 1))
    tasks = [([modes[rk] for rk in ch], cycles, grid, soc_final, powertrain) for ch in mode_chunks]
    summ = {rk: s for ch, res in zip(mode_chunks, runner.map(summarise_modes, tasks, "modes"))
            for rk, s in zip(ch, res)}
    per_key = {k: [(rk, on, mt, summ[rk]) for rk, on, mt in rows]
               for ch, (per, _) in zip(chunks, rel) for k, rows in zip(ch, per)}
    if store is not None:
        store.save_modes(per_key)
    return per_key


def _weighted(r: dict, weights, names) -> float | None:
    vals = [r["fuel_g_by_cycle"].get(n) for n in names]
    if any(v is None for v in vals):
        return None
    return float(sum(w * v for w, v in zip(weights, vals)))


def screen(spec: ScreenSpec, cycles=("us06",), *, weights=None, top: int = 20, soc_final: str = "sustain",
           shift_cost_g: float = 0.0, grid: str = "default", powertrain=None, executor: Executor | None = None,
           workers: int | None = None, client=None, out_dir=None, progress: bool = False, presets: bool = True,
           compare_with=None, rank_presets: bool = False) -> ScreenResult:
    """Certified minimum-fuel ranking of every design of a space.

    Parameters
    ----------
    spec : ScreenSpec
        The space (:func:`~hevpg_modes.screening.space.make_screen_spec`).
    cycles : str, DriveCycle or sequence of them
        Bundled cycle names, CSV paths or cycles.
    weights : sequence of float, optional
        Weight of each cycle in the ranked total (default: equal).
    top : int
        The certified top ``top`` (ranked rows beyond are bounds only).
    soc_final : {"sustain", "free"}
    shift_cost_g : float [g]
        Fixed cost per change of operating mode.
    grid : str
        Control grid of the DP.
    powertrain : Powertrain, optional
        Default: the bundled thesis vehicle.
    executor : concurrent.futures.Executor, optional
        Runs the tasks (not shut down here).
    workers : int, optional
        Without ``executor``/``client``: a process pool of this many workers
        (None or 1: this process).
    client : dask.distributed.Client, optional
        Run on a Dask cluster (``client.get_executor()``).
    out_dir : str or Path, optional
        Keep the mode summaries and the evaluated classes there; a second
        run with the same arguments reuses them (resume after an interrupt).
    progress : bool
        Progress bars on stderr.
    presets : bool
        Also DP the bundled presets of the gear count and find their classes
        (``ScreenResult.presets``; the ``saving_vs_presets_pct`` column).
    compare_with : str or Path, optional
        ``screen.json`` of the space with one gear fewer (same cycles and
        weights): the ``saving_vs_fewer_pct`` column.
    rank_presets : bool
        DP every class whose bound is below the worst preset's total, so
        that each preset's rank is exact (``rank_certified``), not only the
        top ``top``.

    Returns
    -------
    ScreenResult

    Raises
    ------
    DPOptionError
        Bad options, or a battery model without a certificate.
    """
    from ..components.params import load_powertrain
    from .result import ResultStore

    t0 = time.perf_counter()
    powertrain = load_powertrain() if powertrain is None else powertrain
    cycles = _load_cycles(cycles)
    weights = _check(spec, cycles, weights, top, soc_final, shift_cost_g, powertrain)
    names = [c.name for c in cycles]
    fewer = fewer_gear_reference(compare_with, spec.n_pgs, names, weights) if compare_with is not None else None
    store = ResultStore(out_dir, spec, cycles, weights, soc_final, shift_cost_g, grid) if out_dir else None
    own = None
    if client is not None:
        executor = client.get_executor()
    elif executor is None and workers and workers > 1:
        executor = own = make_pool(workers)
    n_batch = max(2 * (workers or 2), 4)
    runner = _Runner(executor, progress)
    stopped = True
    try:
        space = build_space(spec)
        n_workers = workers or getattr(executor, "_max_workers", None) or 2
        per_key = _summaries(space, cycles, grid, soc_final, powertrain, runner, store, n_workers)
        table, key_modes = mode_table(per_key)
        class_modes = [sorted({m for k in c.keys for m in key_modes[k]}) for c in space.classes]
        bounds = class_bounds(table, class_modes, powertrain.battery, float(powertrain.initial_soc), soc_final)
        # A cycle of weight 0 counts for nothing, also where its bound is inf (0 * inf would be nan).
        w = np.asarray(weights)
        weighted_lb = np.where(w > 0, bounds.lower_bound, 0.0) @ w
        ok = bounds.followable & ~bounds.soc_infeasible
        order = [int(i) for i in np.lexsort((np.arange(len(space.classes)), weighted_lb)) if ok[i]]
        task_args = (spec.enumeration.ratios, cycles, grid, soc_final, shift_cost_g, powertrain)

        # The presets are DP-evaluated first only when their totals extend the pruning threshold.
        preset_runs = (_preset_runs(spec.n_pgs, task_args[1:], runner, store, weights, names)
                       if presets and rank_presets else [])
        floor = max([r["weighted_g"] for _, _, r in preset_runs if r["status"] == "ok" and r["weighted_g"]
                     is not None], default=-np.inf)
        results = _branch_and_bound(space, order, weighted_lb, top, task_args, runner, store, n_batch,
                                    weights, names, floor)
        short = _shortfall_fill(space, bounds, results, top, task_args, runner, store, weights, names)
        results.update(short)
        if presets and not rank_presets:
            preset_runs = _preset_runs(spec.n_pgs, task_args[1:], runner, store, weights, names)
        stopped = False
    finally:
        # On an interrupt the workers are terminated, not waited for (run_control).
        stop_pool(own, wait=not stopped)
    rows = build_rows(space, bounds, weighted_lb, results, names, weights, table, class_modes,
                      [float(c.dt_s) for c in cycles])
    class_relations = [frozenset(table.relation_keys[m] for m in cm) for cm in class_modes]
    found = locate_presets(preset_runs, rows, class_relations)
    add_savings(rows, found, fewer)
    counts = {"designs": space.n_designs, "design_classes": len(space.classes), "distinct_modes": table.n_modes,
              "dp_runs": len(results), "runtime_s": time.perf_counter() - t0}
    return ScreenResult(spec, names, weights, soc_final, top, rows, space, counts, found, fewer)


def _preset_runs(n_pgs, dp_args, runner, store, weights, names) -> list:
    """``(name, topology, result)`` of each bundled preset of the gear count (stored for resume like classes)."""
    tasks = preset_tasks(n_pgs)
    done = store.load_results() if store is not None else {}
    todo = [(name, topo) for name, topo in tasks if f"preset:{name}" not in done]
    fresh = runner.map(dp_topology, [(topo,) + tuple(dp_args) for _, topo in todo], "presets")
    for (name, _), r in zip(todo, fresh):
        done[f"preset:{name}"] = r
        if store is not None:
            store.append_result(f"preset:{name}", r)
    out = []
    for name, topo in tasks:
        r = dict(done[f"preset:{name}"])
        r["weighted_g"] = _weighted(r, weights, names)
        out.append((name, topo, r))
    return out


def _branch_and_bound(space, order, weighted_lb, top, task_args, runner, store, n_batch, weights, names,
                      floor=-np.inf):
    """DPs by increasing bound while the bound can beat the k-th best total (or ``floor``), weighted totals filled in.

    ``floor`` (a preset's total with ``rank_presets``) keeps evaluating every
    class whose bound is below it, so that the preset's rank is exact.
    """
    done = store.load_results() if store is not None else {}
    results: dict = {}
    best: list = []
    pos = 0
    while pos < len(order):
        kth = max(sorted(best)[top - 1], floor) if len(best) >= top else np.inf
        batch = []
        while pos < len(order) and len(batch) < n_batch:
            i = order[pos]
            if weighted_lb[i] > kth * (1 + _PRUNE_RTOL) + 1e-9:
                pos = len(order)
                break
            batch.append(i)
            pos += 1
        _evaluate(space, batch, done, task_args, runner, store)
        for i in batch:
            r = dict(done[class_id(space.classes[i].keys)])
            r["weighted_g"] = _weighted(r, weights, names)
            results[i] = r
            if r["status"] == "ok" and r["weighted_g"] is not None:
                best.append(r["weighted_g"])
    return results


def _evaluate(space, batch, done, task_args, runner, store) -> None:
    """DP the classes of ``batch`` not yet in ``done`` (updated, and appended to the store)."""
    todo = [i for i in batch if class_id(space.classes[i].keys) not in done]
    if not todo:
        return
    fresh = runner.map(dp_design, [(space.classes[i].representative,) + task_args for i in todo], "DP")
    for i, r in zip(todo, fresh):
        cid = class_id(space.classes[i].keys)
        done[cid] = r
        if store is not None:
            store.append_result(cid, r)


def _shortfall_fill(space, bounds, results, top, task_args, runner, store, weights, names) -> dict:
    """When fewer than ``top`` classes can follow: DP the ones falling short least (by unmet seconds)."""
    n_ok = sum(1 for r in results.values() if r["status"] == "ok")
    if n_ok >= top:
        return {}
    short = np.flatnonzero(~bounds.followable)
    unmet = bounds.unmet_steps.sum(axis=1)
    chosen = [int(i) for i in short[np.lexsort((short, unmet[short]))][: top - n_ok]]
    done = store.load_results() if store is not None else {}
    _evaluate(space, chosen, done, task_args, runner, store)
    out = {}
    for i in chosen:
        r = dict(done[class_id(space.classes[i].keys)])
        r["weighted_g"] = _weighted(r, weights, names)
        out[i] = r
    return out
