"""``size_screen``: the certified minimum-fuel ranking of every design of a space over a grid of sizing variants.

1. Per variant (:mod:`~hevpg_modes.design.sizing.variables`): its spec (ratios,
   final drive), its powertrain (:func:`~hevpg_modes.design.sizing.scaling.scaled_powertrain`),
   its space, per-mode summaries and class bounds
   (:func:`~hevpg_modes.design.screening.branch.prepare_variant`).  Summaries are
   shared between variants with the same powertrain: a mode whose speed and
   torque maps do not depend on the ratios is evaluated once.
2. One branch and bound over the (variant, class) pairs of every variant
   (:func:`~hevpg_modes.design.screening.branch.branch_and_bound`): the global
   k-th best prunes every variant.
3. Requirements (``--require``): checked on each pair the branch and bound
   reaches, before its DP; a failing pair is reported with the failing
   figure and does not count for the k-th best, so the top k are the best
   designs that meet the requirements.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import TYPE_CHECKING, Any

from hevpg_modes.base.run_control import make_pool, stop_pool
from hevpg_modes.components.params import Powertrain, load_powertrain
from hevpg_modes.constants import DEFAULT_CYCLE
from hevpg_modes.design.objective import Objective
from hevpg_modes.design.performance.metrics import performance_figures
from hevpg_modes.design.performance.requirements import check_requirements, parse_requirements_text, requirement_inputs
from hevpg_modes.design.screening.branch import Variant, branch_and_bound, prepare_variant, shortfall_fill
from hevpg_modes.design.screening.result import ResultStore, build_rows, transition_tag
from hevpg_modes.design.screening.run import check_screen_options, load_cycles, resolve_objective
from hevpg_modes.design.screening.runner import Runner
from hevpg_modes.design.sizing.result import SizingResult, sizing_rows
from hevpg_modes.design.sizing.scaling import CostModel, scaled_powertrain
from hevpg_modes.design.sizing.variables import SizingVariant, variant_spec
from hevpg_modes.energy.dp.options import DPOptions, resolve_options
from hevpg_modes.errors import OptionError

if TYPE_CHECKING:  # the types only (Dask is the optional [cluster] extra)
    from distributed import Client

    from hevpg_modes.cycles.drive_cycle import DriveCycle
    from hevpg_modes.design.screening.space import ScreenSpec
    from hevpg_modes.gears.topology import Topology

__all__ = ["size_screen", "RequirementGate"]


class RequirementGate:
    """``admit(v, i)`` of the branch and bound: the performance figures of a pair against the requirements.

    ``follow=CYCLE`` for a screened cycle is read from the class bounds (the
    same per-step feasibility); the other figures come from
    :func:`~hevpg_modes.design.performance.metrics.performance_figures` of the pair's first
    member with the variant's powertrain.

    Parameters
    ----------
    text : str
        ``accel_0_100_s<=10,grade_pct@30kmh>=30,follow=us06``.
    variants : list of Variant
    cycle_names : list of str
        Screened cycles.
    topology_of : callable
        ``topology_of(v, i)`` -> Topology.
    """

    def __init__(self, text: str, variants: Sequence[Variant], cycle_names: Sequence[str],
                 topology_of: Callable[[int, int], Topology]) -> None:

        self.text = text
        self.requirements = parse_requirements_text(text)
        self.variants, self.names, self.topology_of = variants, list(cycle_names), topology_of
        self.checked: dict = {}

    def _follow_screened(self, v, i, req):
        var = self.variants[v]
        c = self.names.index(req.limit)
        dt = float(var.task_args[1][c].dt_s)
        short = float(var.bounds.unmet_steps[i, c]) * dt
        return {"requirement": req.text, "figure": "follow", "value": short, "limit": req.limit,
                "unit": "s short", "passed": short == 0.0}

    def check(self, v: int, i: int) -> list[dict]:
        """Every requirement of pair ``(v, i)``: dicts ``requirement, figure, value, limit, unit, passed``.

        Parameters
        ----------
        v, i : int
            Variant and class index.

        Returns
        -------
        list of dict
        """
        hit = self.checked.get((v, i))
        if hit is not None:
            return hit

        screened = [r for r in self.requirements if r.figure == "follow" and r.limit in self.names]
        rest = [r for r in self.requirements if r not in screened]
        out = [self._follow_screened(v, i, r) for r in screened]
        if rest:
            figures = performance_figures(self.topology_of(v, i), self.variants[v].powertrain,
                                          **requirement_inputs(rest))
            out += [{"requirement": c.text, "figure": c.figure, "value": c.value, "limit": c.limit,
                     "unit": c.unit, "passed": bool(c.passed)} for c in check_requirements(figures, rest)]
        self.checked[(v, i)] = out
        return out

    def __call__(self, v: int, i: int) -> list[dict] | None:
        failed = [c for c in self.check(v, i) if not c["passed"]]
        return failed or None


def _powertrains(base, variants, costs):
    """One scaled powertrain per distinct (scales, final drive), shared by the variants that have them."""
    cache, out = {}, []
    for var in variants:
        key = (var.scales, var.final_drive)
        if key not in cache:
            fd = None if var.final_drive is None else float(var.final_drive)
            cache[key] = scaled_powertrain(base, var.scales, fd, costs)
        out.append((key, cache[key]))
    return out


def size_screen(spec: ScreenSpec,
                cycles: str | DriveCycle | Iterable[str | os.PathLike[str] | DriveCycle] = (DEFAULT_CYCLE,),
                variants: Iterable[SizingVariant] | None = None, options: DPOptions | None = None, *,
                weights: Sequence[float] | None = None, objective: Objective | None = None, top: int = 20,
                powertrain: Powertrain | None = None, executor: Executor | None = None, workers: int | None = None,
                client: Client | None = None, out_dir: str | os.PathLike[str] | None = None, progress: bool = False,
                require: str | None = None, costs: CostModel | None = None, **changes: Any) -> SizingResult:
    """Certified top designs over every (variant, design class) pair of a space.

    Parameters
    ----------
    spec : ScreenSpec
        The space (:func:`~hevpg_modes.design.screening.space.make_screen_spec`).
    cycles : str, DriveCycle or sequence of them
    variants : sequence of SizingVariant, optional
        The sizing grid (:func:`~hevpg_modes.design.sizing.variables.variant_grid`);
        default: today's values only.
    options : DPOptions, optional
        The DP's options, as :func:`~hevpg_modes.design.screening.run.screen`.
    weights : sequence of float, optional
        Cycle weights (a shorthand for ``objective=Objective(weights=...)``).
    objective : Objective, optional
        What is ranked (default: the weighted fuel); its
        ``requirement_penalty_g`` makes ``require`` a penalty instead of a
        constraint.
    top : int
        The certified top ``top`` over all variants.
    powertrain : Powertrain, optional
        The vehicle the scale factors apply to (default: the bundled one).
    executor, workers, client
        As :func:`~hevpg_modes.design.screening.run.screen`.
    out_dir : str or Path, optional
        Resume files, one screening folder per variant.
    progress : bool
        Progress bars on stderr.
    require : str, optional
        Performance requirements (``accel_0_100_s<=10,follow=us06``).
    costs : CostModel, optional
        Mass and cost proxy (default :class:`~hevpg_modes.design.sizing.scaling.CostModel`).
    **changes
        :class:`~hevpg_modes.energy.dp.options.DPOptions` fields by name; they replace those of ``options``.

    Returns
    -------
    SizingResult
    """

    costs = CostModel() if costs is None else costs
    t0 = time.perf_counter()
    base = load_powertrain() if powertrain is None else powertrain
    variants = list(variants) if variants else [SizingVariant()]
    if not all(isinstance(v, SizingVariant) for v in variants):
        raise OptionError("size_screen: variants must be SizingVariant (sizing.variables.variant_grid)")
    cycles = load_cycles(cycles)
    options = resolve_options(options, changes, where="size_screen")
    objective = resolve_objective(objective, weights)
    weights = check_screen_options(spec, cycles, objective, top, options, base)
    soc_final = options.soc_final
    names = [c.name for c in cycles]
    own: ProcessPoolExecutor | None = None
    if client is not None:
        executor = client.get_executor()
        # the cluster's worker threads size the mode chunks and DP batches, as --workers does
        workers = workers or sum(client.nthreads().values()) or None
    elif executor is None and workers and workers > 1:
        executor = own = make_pool(workers)
    runner = Runner(executor, progress)
    n_workers = workers or getattr(executor, "_max_workers", None) or 2
    shared: dict = {}
    prepared: list[Variant] = []
    specs: list[tuple[ScreenSpec, str | None]] = []
    stopped = True
    try:
        for n, (var, (key, pt)) in enumerate(zip(variants, _powertrains(base, variants, costs))):
            spec_v, fd = variant_spec(spec, var)
            tag = "|".join(t for t in ("" if var.scales.is_unit else var.scales.label(),
                                       transition_tag(options.transition_costs)) if t)
            store = (ResultStore(out_dir, spec_v, cycles, weights, soc_final, options.shift_cost_g, options.grid_name,
                                 tag) if out_dir else None)
            label = f" {n + 1}/{len(variants)}" if len(variants) > 1 else ""
            prepared.append(prepare_variant(spec_v, cycles, objective, options, pt, runner, store, n_workers,
                                            shared.setdefault(key, {}), fd, label))
            specs.append((spec_v, fd))

        def topology_of(v, i):
            spec_v, fd = specs[v]
            return prepared[v].space.classes[i].representative.to_topology(spec_v.enumeration.ratios,
                                                                           final_drive=fd)

        gate = RequirementGate(require, prepared, names, topology_of) if require else None
        results, rejected = branch_and_bound(prepared, top, runner, max(2 * (workers or 2), 4), objective, names,
                                             admit=gate)
        shortfall_fill(prepared, results, top, runner, objective, names)
        stopped = False
    finally:
        stop_pool(own, wait=not stopped)
    per_variant: list[list[dict]] = []
    for v, prep in enumerate(prepared):
        rows = build_rows(prep.space, prep.bounds, prep.weighted_lb, results[v], names, prep.table,
                          prep.class_modes, [float(c.dt_s) for c in cycles])
        per_variant.append(rows)
    rows = sizing_rows(per_variant, variants, prepared, rejected, gate, costs, objective)
    n_designs = sum(var.space.n_designs for var in prepared)
    counts = {"variants": len(variants), "designs": n_designs,
              "design_classes": sum(len(var.space.classes) for var in prepared),
              "distinct_modes": sum(len(s) for s in shared.values()),
              "dp_runs": sum(len(r) for r in results), "rejected": sum(len(r) for r in rejected),
              "pruned": sum(1 for v, var in enumerate(prepared) for i in var.order
                            if i not in results[v] and i not in rejected[v]),
              "followable": sum(len(var.order) for var in prepared),
              "runtime_s": time.perf_counter() - t0}
    return SizingResult(spec, names, weights, soc_final, top, rows, variants, specs, prepared, counts, require,
                        options, objective)
