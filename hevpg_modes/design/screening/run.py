"""``screen``: the certified branch-and-bound over every design class of a space.

1. The space (:func:`~hevpg_modes.design.screening.space.build_space`): designs and
   their classes, built in chunks of layouts on the executor, merged as they
   arrive and saved per chunk in the resume folder.
2. The distinct column-space keys, in chunks, on the executor: their modes
   and per-mode summaries (:func:`~hevpg_modes.design.screening.modes_cache.summarise_keys`).
3. All classes at once: followability, SoC feasibility, lower bounds
   (:func:`~hevpg_modes.design.screening.bound.class_bounds`).
4. DPs (:func:`dp_design`, ``run_dp`` on the class's first member) in order of
   increasing bound, in batches, only while the bound does not exceed the
   current k-th best total: the top k equal those of a DP of every design.

Every task is a pure function of picklable data, so any
:class:`concurrent.futures.Executor` runs it (a process pool, or a Dask
``Client.get_executor()``).
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import TYPE_CHECKING, Any

import numpy as np

from hevpg_modes.base.request_size import check_screen_space_size, screen_space_memory_bytes
from hevpg_modes.base.run_control import make_pool, stop_pool
from hevpg_modes.components.battery import EnergyCountingBattery
from hevpg_modes.components.params import Powertrain, load_powertrain
from hevpg_modes.constants import DEFAULT_CYCLE
from hevpg_modes.cycles.drive_cycle import DriveCycle, load_cycle
from hevpg_modes.design.objective import OBJECTIVE_COLUMN, Objective
from hevpg_modes.design.screening.branch import (
    KEY_CHUNK,
    Variant,
    branch_and_bound,
    prepare_variant,
    shortfall_fill,
)
from hevpg_modes.design.screening.references import (
    add_savings,
    best_design_has,
    fewer_gear_reference,
    locate_presets,
    preset_tasks,
    reference_runs,
)
from hevpg_modes.design.screening.result import ResultStore, ScreenResult, build_rows, mark_certificates, transition_tag
from hevpg_modes.design.screening.runner import Runner
from hevpg_modes.design.screening.space import (
    DesignSpace,
    ScreenSpec,
    build_space,
    design_count,
    space_layouts,
)
from hevpg_modes.design.screening.tasks import class_id, dp_design, dp_topology
from hevpg_modes.energy.dp.options import DPOptions, resolve_options
from hevpg_modes.errors import DPOptionError
from hevpg_modes.gears.topology import Topology, load_topology

if TYPE_CHECKING:  # the type only: Dask is the optional [cluster] extra
    from distributed import Client

#: Column-space keys per task of the exact algebra (a test sets it to 1).
_KEY_CHUNK = KEY_CHUNK
#: Measured costs of the phases (2 cores, AMD EPYC; docs/screening.md, "Large spaces"), for the estimates only:
#: CPU seconds per design of the space build, per column-space key of the exact algebra, per distinct mode and
#: cycle step of the summaries (0.010 s per mode on the 600 steps of US06: measured 4.4 ms CPU for 2-PG modes,
#: ``bench_screen.py --mode-phase``, and about 8 ms for the modes of a 3-PG two-link part, RESULTS S16), and wall
#: seconds per DP and step.  A 3-PG two-link part's build: 32 us a design, its keys 4.4 ms each (RESULTS S13b,
#: ``bench_screen.py --build-phase``).
_BUILD_CPU_S_PER_DESIGN = 40e-6
_KEY_CPU_S = 4.4e-3
_MODE_CPU_S_PER_STEP = 0.010 / 600
#: CPU seconds of one DP per step and operating mode of the class (US06, default grid: 0.15-0.55 s for 1-2 PG
#: designs, 2.9 s for 3-PG designs of 18-21 modes).
_DP_CPU_S_PER_MODE_STEP = 2.4e-4
#: The final-SoC conditions the screening's bounds certify.
SCREEN_SOC_FINAL_OPTIONS = ("sustain", "free")

__all__ = ["screen", "dp_design", "dp_topology", "class_id", "check_screen_options", "resolve_objective",
           "load_cycles", "preset_runs"]


def load_cycles(cycles: str | DriveCycle | Iterable[str | os.PathLike[str] | DriveCycle]) -> list[DriveCycle]:
    """Drive cycles from names, CSV paths or cycles.

    Parameters
    ----------
    cycles : str, DriveCycle or sequence of them

    Returns
    -------
    list of DriveCycle
    """

    if isinstance(cycles, (str, DriveCycle)):
        cycles = [cycles]
    return [c if isinstance(c, DriveCycle) else load_cycle(c) for c in cycles]


def check_screen_options(spec: ScreenSpec, cycles: Sequence[DriveCycle], objective: Objective, top: int, options: DPOptions,
                         powertrain: Powertrain, top_per_group: int = 0) -> list[float]:
    """Check the options of a screening; the weights (default: equal).

    Parameters
    ----------
    spec : ScreenSpec
    cycles : list of DriveCycle
    objective : Objective
        What is ranked (its cycle weights are checked against the cycles).
    top : int
    options : DPOptions
        Checked for what the screening's certificate supports: ``soc_final``
        ``sustain`` or ``free``, a grid given by name, no ``soc_target``,
        ``repeat`` 1, not ``strict``, no thesis shift penalty.
    powertrain : Powertrain
    top_per_group : int
        An integer >= 0.

    Returns
    -------
    list of float

    Raises
    ------
    DPOptionError
    """

    if not isinstance(options, DPOptions):
        raise DPOptionError(f"screen: options must be a DPOptions, got {options!r}")
    if options.soc_final not in SCREEN_SOC_FINAL_OPTIONS:
        raise DPOptionError(f"screen: soc_final must be 'sustain' or 'free', got {options.soc_final!r}")
    unsupported = [name for name, bad in (("soc_target", options.soc_target is not None),
                                          ("repeat", options.repeat != 1), ("strict", options.strict),
                                          ("shift_penalty", options.applies_shift_penalty),
                                          ("grid", not isinstance(options.grid, str))) if bad]
    if unsupported:
        raise DPOptionError(f"screen: the screening's certificate does not support {', '.join(unsupported)} "
                            f"(got {', '.join(f'{n}={getattr(options, n)!r}' for n in unsupported)})")
    if not isinstance(spec, ScreenSpec):
        raise DPOptionError("screen: spec must be a ScreenSpec (make_screen_spec)")
    if isinstance(top, bool) or not isinstance(top, int) or top < 1:
        raise DPOptionError(f"screen: top must be a positive integer, got {top!r}")
    if isinstance(top_per_group, bool) or not isinstance(top_per_group, int) or top_per_group < 0:
        raise DPOptionError(f"screen: top_per_group must be an integer >= 0, got {top_per_group!r}")
    if type(powertrain.battery) is not EnergyCountingBattery:
        raise DPOptionError("screen: the certificate needs the energy-counting battery (SoC-independent SoC change)")
    if not isinstance(objective, Objective):
        raise DPOptionError(f"screen: objective must be an Objective, got {objective!r}")
    try:
        return objective.cycle_weights(len(cycles))
    except DPOptionError as exc:
        raise DPOptionError(f"screen: {exc}") from exc


def resolve_objective(objective: Objective | None, weights: Sequence[float] | None) -> Objective:
    """The objective of a screening call: ``objective`` (default fuel only) with ``weights`` if given.

    Parameters
    ----------
    objective : Objective, optional
    weights : sequence of float, optional
        Cycle weights (a shorthand for ``Objective(weights=...)``).

    Returns
    -------
    Objective

    Raises
    ------
    DPOptionError
        Weights given twice, or bad weights.
    """
    objective = Objective() if objective is None else objective
    if weights is None:
        return objective
    if objective.weights is not None:
        raise DPOptionError("screen: give the cycle weights once, in weights= or in the Objective")
    try:
        return dataclasses.replace(objective, weights=tuple(weights))
    except (TypeError, ValueError) as exc:
        raise DPOptionError(f"screen: cycle weights must be numbers, got {weights!r}") from exc


def screen(spec: ScreenSpec, cycles: str | DriveCycle | Iterable[str | os.PathLike[str] | DriveCycle] = (DEFAULT_CYCLE,),
           options: DPOptions | None = None, *, weights: Sequence[float] | None = None,
           objective: Objective | None = None, top: int = 20, powertrain: Powertrain | None = None,
           executor: Executor | None = None, workers: int | None = None, client: Client | None = None,
           out_dir: str | os.PathLike[str] | None = None, progress: bool = False, presets: bool = True,
           compare_with: str | os.PathLike[str] | None = None, rank_presets: bool = False,
           rank: Sequence[Topology | str | os.PathLike[str]] = (), top_per_group: int = 1,
           mode_cache: str | os.PathLike[str] | None = None, rank_budget: int | None = None,
           log: Callable[[str], object] | None = None, prior: Mapping[str, float] | None = None,
           **changes: Any) -> ScreenResult:
    """Certified minimum-fuel ranking of every design of a space.

    Parameters
    ----------
    spec : ScreenSpec
        The space (:func:`~hevpg_modes.design.screening.space.make_screen_spec`).
    cycles : str, DriveCycle or sequence of them
        Bundled cycle names, CSV paths or cycles.
    weights : sequence of float, optional
        Weight of each cycle in the ranked total (default: equal); ``objective=Objective(weights=...)`` for short.
    objective : Objective, optional
        What is ranked (:class:`~hevpg_modes.design.objective.Objective`; default: the weighted fuel).
    options : DPOptions, optional
        The DP's options, the same object and defaults as
        :func:`~hevpg_modes.energy.dp.run_dp` (physical transition costs), so
        that the screened fuel of a design is what ``run_dp`` gives it (the
        bounds see its transition costs: docs/screening.md); ``soc_final`` ``sustain`` or ``free``.
    top : int
        The certified top ``top`` (ranked rows beyond are bounds only).
    top_per_group : int
        Also certify the best ``top_per_group`` of each clutch count (0: off; :meth:`ScreenResult.best_per_clutches`).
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
        Resume folder: the space (per chunk while built), mode summaries and evaluated classes, reused by a rerun.
    progress : bool
        Progress bars on stderr, and (without ``log``) the estimate of each
        phase's size and time before it starts.
    log : callable, optional
        Writes the estimate lines (one string each) instead of stderr.
    presets : bool
        Also DP the bundled presets of the gear count and find their classes
        (``ScreenResult.presets``; the ``saving_vs_presets_pct`` column).
    compare_with : str or Path, optional
        ``screen.json`` of the space with one gear fewer (same cycles and
        weights): the ``saving_vs_fewer_pct`` column.
    rank : sequence of Topology or str or path-like
        Topologies (files, preset names) to rank exactly in this space: each
        is DP-evaluated first and every class that could beat it is too, so
        its rank is certified; ``ScreenResult.ranked`` says where it ranks,
        the best design, and what that design has that it lacks.
    rank_presets : bool
        DP every class whose bound is below the worst preset's total: each preset's rank exact (``rank_certified``).
    mode_cache : str or path-like, optional
        The persistent mode cache: ``"on"``, a folder, or None/``"off"`` (docs/screening.md).
    rank_budget : int, optional
        At most this many DPs for the ranks beyond the certified top (None: exact ranks); see docs/screening.md.
    prior : mapping, optional
        Class id -> objective value [g] found by other runs of the same space and
        options (finished parts, :func:`~hevpg_modes.io.outputs.merge.finished_part_values`):
        they count for the k-th best, so fewer classes are DP-evaluated; the
        merge (:func:`~hevpg_modes.io.outputs.merge.merge_parts`) certifies the whole space.
    **changes
        :class:`~hevpg_modes.energy.dp.options.DPOptions` fields by name
        (``transition_costs="off"``, ``soc_final="free"``, ``grid="coarse"``,
        ``shift_cost_g=1.0``); they replace those of ``options``.

    Returns
    -------
    ScreenResult

    Raises
    ------
    DPOptionError
        Bad options, or a battery model without a certificate.
    RequestTooLargeError
        The design space's estimated memory is above the ``memory_gib``
        limit (:mod:`hevpg_modes.base.request_size`; ``--max-memory-gib``).
    """

    t0 = time.perf_counter()
    powertrain = load_powertrain() if powertrain is None else powertrain
    cycles = load_cycles(cycles)
    options = resolve_options(options, changes, where="screen")
    objective = resolve_objective(objective, weights)
    rank_tasks = _load_ranked(rank)
    weights = check_screen_options(spec, cycles, objective, top, options, powertrain, top_per_group)
    soc_final = options.soc_final
    names = [c.name for c in cycles]
    fewer = fewer_gear_reference(compare_with, spec.n_pgs, names, weights) if compare_with is not None else None
    store = (ResultStore(out_dir, spec, cycles, weights, soc_final, options.shift_cost_g, options.grid_name,
                         transition_tag(options.transition_costs)) if out_dir else None)
    executor, own, runner, estimates, n_workers, n_batch = _execution(executor, workers, client, progress, log, cycles)
    stopped = True
    try:
        var = _variant(spec, cycles, objective, options, powertrain, runner, store, n_workers, estimates, top, n_batch,
                       mode_cache)
        # dp_topology's arguments after the topology (cycles, options, powertrain): no sizing variant's final drive.
        dp_args = var.task_args[1:4]
        presets_done, rank_done, floor = _references_first(spec.n_pgs, presets and rank_presets, rank_tasks, dp_args,
                                                           runner, store, objective, names)
        results = _search(var, top, runner, n_batch, objective, names, floor, top_per_group, rank_budget, prior)
        if presets and not rank_presets:
            presets_done = preset_runs(spec.n_pgs, dp_args, runner, store, objective, names)
        stopped = False
    finally:
        runner.close()
        # On an interrupt the workers are terminated, not waited for (run_control).
        stop_pool(own, wait=not stopped)
    rows = _ranked_rows(var, results[0], cycles, top, top_per_group)
    found, ranked = _located(var, rows, presets_done, rank_done, fewer)
    return ScreenResult(spec, names, weights, soc_final, top, rows, var.space, _counts(var, results[0], t0), found,
                        fewer, options, objective, ranked, top_per_group)


def _search(var, top, runner, n_batch, objective, names, floor, top_per_group, rank_budget, prior) -> list[dict]:
    """The branch and bound of a screening's one variant (counting the prior's values), then the shortfall fill."""
    outside = _outside(var, prior, runner)
    results, _ = branch_and_bound([var], top, runner, n_batch, objective, names, floor, top_per_group=top_per_group,
                                  floor_budget=rank_budget, prior_best=outside)
    shortfall_fill([var], results, top, runner, objective, names, known=len(outside))
    return results


def _outside(var: Variant, prior: Mapping[str, float] | None, runner: Runner) -> list[float]:
    """The prior values of classes not in this run's space (a class of two parts counts once: its DP here)."""
    if not prior:
        return []
    mine = {class_id(c.keys) for c in var.space.classes}
    values = [float(v) for cid, v in prior.items() if cid not in mine and v is not None and np.isfinite(v)]
    if values:
        runner.note(f"prior: {len(values):,} DP results of other parts of the space count for the k-th best "
                    f"(best {min(values):.2f} g): a class is pruned when its bound exceeds the k-th best of both")
    return values


def _counts(var: Variant, results: dict, t0: float) -> dict:
    """The sizes of a finished screening: designs, classes, distinct modes, DPs and the wall time [s]."""
    return {"designs": var.space.n_designs, "design_classes": len(var.space.classes),
            "distinct_modes": var.table.n_modes, "dp_runs": len(results), "runtime_s": time.perf_counter() - t0}


def _execution(executor, workers, client, progress, log, cycles) -> tuple:
    """The executor (and the pool this run owns), the runner, its estimates, the worker count and the DP batch size.

    On a Dask cluster its worker threads size the mode chunks and DP batches, as ``--workers N`` does
    (2 while the cluster has no worker yet).
    """
    executor, own = _executor(executor, workers, client)
    if client is not None and not workers:
        workers = sum(client.nthreads().values()) or 2
    n_batch = max(2 * (workers or 2), 4)
    runner, estimates, n_workers = _runner(executor, workers, progress, log, cycles)
    return executor, own, runner, estimates, n_workers, n_batch


def _located(var, rows, presets_done, rank_done, fewer):
    """Where the presets and the ranked topologies are among ``rows`` (the saving columns added in place)."""
    class_relations = [frozenset(var.table.relation_keys[m] for m in cm) for cm in var.class_modes]
    found = locate_presets(presets_done, rows, class_relations, var.spec)
    ranked = [dict(entry, **best_design_has(rows, entry))
              for entry in locate_presets(rank_done, rows, class_relations, var.spec)]
    add_savings(rows, found, fewer)
    return found, ranked


def _variant(spec, cycles, objective, options, powertrain, runner, store, n_workers, estimates, top, n_batch,
             mode_cache=None) -> Variant:
    """The space built on the executor (:func:`_build`), then its modes and bounds, each phase announced."""
    space = _build(spec, runner, store, n_workers)
    estimates.n_classes = len(space.classes)
    t0 = time.perf_counter()
    var = prepare_variant(spec, cycles, objective, options, powertrain, runner, store, n_workers,
                          key_chunk=_KEY_CHUNK, mode_cache=mode_cache, space=space)
    n_steps = sum(c.n_steps for c in cycles)
    runner.note(f"modes and bounds: {var.table.n_modes:,} distinct modes; {time.perf_counter() - t0:.1f} s")
    # The classes DP-ed first are those of the lowest bounds: their mode count sizes the estimate.
    n_modes = float(np.median([len(var.class_modes[i]) for i in var.order[:200]])) if var.order else 0.0
    runner.note(f"bounds: {len(space.classes):,} classes, {len(var.order):,} can follow and meet the SoC "
                f"condition; DPs by increasing bound while it can beat the top {top} (at most "
                f"{len(var.order):,}, {n_batch // 2 + 1} at a time, about "
                f"{_DP_CPU_S_PER_MODE_STEP * n_steps * n_modes:.1f} s each per worker: {n_modes:.0f} modes a class)")
    runner.expect("DP", len(var.order))
    return var


def _runner(executor, workers, progress, log, cycles) -> tuple[Runner, _Estimates, int]:
    """The runner of a screening's tasks (its bars, and its estimate lines on ``log`` or stderr), its estimates."""
    n_workers = workers or getattr(executor, "_max_workers", None) or (2 if executor is not None else 1)
    lines = log if log is not None else (_stderr_line if progress else None)
    estimates = _Estimates(n_workers, sum(c.n_steps for c in cycles))
    return Runner(executor, progress, lines, estimates), estimates, n_workers


def _stderr_line(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def _duration(seconds: float) -> str:
    """``40 s``, ``12 min``, ``3.4 h``."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


class _Estimates:
    """The line :class:`Runner` writes before the key and mode phases: their size and expected time."""

    def __init__(self, n_workers: int, n_steps: int) -> None:
        self.n_workers, self.n_steps = max(int(n_workers), 1), int(n_steps)
        self.n_classes = 0  # set when the space is built: the bounds that follow the modes

    def __call__(self, desc: str, tasks: Sequence[tuple]) -> str | None:
        if desc.startswith("keys"):
            n = sum(len(t[0]) for t in tasks)
            return (f"{desc}: {n:,} distinct column-space keys in {len(tasks):,} tasks (their modes, exact algebra), "
                    f"about {_duration(n * _KEY_CPU_S / self.n_workers)} on {self.n_workers} worker(s)")
        if desc.startswith("modes"):
            n = sum(len(t[0]) for t in tasks)
            return (f"{desc}: {n:,} distinct modes in {len(tasks):,} tasks (per-step summaries over {self.n_steps:,} "
                    f"steps), about {_duration(n * _MODE_CPU_S_PER_STEP * self.n_steps / self.n_workers)} on "
                    f"{self.n_workers} worker(s); then the bounds of {self.n_classes:,} classes (one vectorised pass)")
        return None


def _build(spec: ScreenSpec, runner: Runner, store: ResultStore | None, n_workers: int) -> DesignSpace:
    """The design space on the runner's executor, with its estimate, refusal above the limit, progress and checkpoints."""
    e = spec.enumeration
    runner.note(f"layouts: the layouts of {e.n_pgs} PG(s) with {e.links} link(s)"
                + (" in every gear order" if spec.ratio_orders == "all" else ""))
    layouts = space_layouts(spec)
    designs = design_count(spec, layouts)
    what = (f"{e.n_pgs} PG(s), {e.links} link(s), at most {spec.max_clutches} clutches: {len(layouts):,} layouts")
    runner.note(f"space: {len(layouts):,} layouts, {designs:,} designs (at most as many classes), about "
                f"{screen_space_memory_bytes(designs) / 2**30:.1f} GiB; build about "
                f"{_duration(designs * _BUILD_CPU_S_PER_DESIGN / max(n_workers, 1))} on {n_workers} worker(s)")
    check_screen_space_size(designs, what)
    t0 = time.perf_counter()
    bar = runner.bar(len(layouts), "space (layouts)")
    try:
        space = build_space(spec, lambda done: bar.update(done - bar.n), executor=runner.executor, checkpoint=store,
                            in_flight=2 * max(n_workers, 1), layouts=layouts)
    finally:
        bar.close()
    runner.note(f"space: {space.n_designs:,} designs, {len(space.classes):,} classes ({len(space.empty):,} designs "
                f"without a useful state), {len(space.distinct_keys()):,} distinct column-space keys; "
                f"{time.perf_counter() - t0:.1f} s")
    return space


def _executor(executor, workers, client) -> tuple[Executor | None, ProcessPoolExecutor | None]:
    """The executor of the tasks, and the process pool made here (to be stopped here), if any."""
    if client is not None:
        return client.get_executor(), None
    if executor is None and workers and workers > 1:
        own = make_pool(workers)
        return own, own
    return executor, None


def _ranked_rows(var: Variant, results: dict, cycles: Sequence[DriveCycle], top: int, top_per_group: int) -> list[dict]:
    """The ranked rows of the one variant of a screening, with their certificates."""
    rows = build_rows(var.space, var.bounds, var.weighted_lb, results, [c.name for c in cycles], var.table,
                      var.class_modes, [float(c.dt_s) for c in cycles])
    mark_certificates(rows, top, top_per_group)
    return rows


def _load_ranked(rank) -> list[tuple[str, Topology]]:
    """``(name, topology)`` of the topologies to rank, loaded before any work so that a bad file fails at once."""
    return [(t.name, t) for t in (s if isinstance(s, Topology) else load_topology(s) for s in rank)]


def _references_first(n_pgs, with_presets, rank_tasks, dp_args, runner, store, objective, names):
    """The DPs of the references to rank exactly, before the search, and the pruning floor their totals set."""
    # The presets are DP-evaluated first only when their totals extend the pruning threshold.
    presets_done = preset_runs(n_pgs, dp_args, runner, store, objective, names) if with_presets else []
    rank_done = reference_runs(rank_tasks, "rank", dp_args, runner, store, objective, names)
    floor = max([r[OBJECTIVE_COLUMN] for _, _, r in presets_done + rank_done if r["status"] == "ok"
                 and r[OBJECTIVE_COLUMN] is not None], default=-np.inf)
    return presets_done, rank_done, floor


def preset_runs(n_pgs: int, dp_args: tuple, runner: Runner, store: ResultStore | None, objective: Objective,
                names: Sequence[str]) -> list[tuple[str, Topology, dict]]:
    """``(name, topology, result)`` of each bundled preset of the gear count (stored for resume like classes).

    Parameters
    ----------
    n_pgs : int
    dp_args : tuple
        Arguments of :func:`~hevpg_modes.design.screening.tasks.dp_topology` after the topology.
    runner : Runner
    store : ResultStore or None
    objective : Objective
    names : list of str
        Cycle names.

    Returns
    -------
    list of (str, Topology, dict)
    """
    return reference_runs(preset_tasks(n_pgs), "preset", dp_args, runner, store, objective, names)
