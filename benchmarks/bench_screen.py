"""Benchmark of ``hevpg screen``: designs, classes, distinct modes, DPs run, share pruned, wall time.

    python benchmarks/bench_screen.py --pgs 2                 # every 2-PG design, <= 3 clutches, US06
    python benchmarks/bench_screen.py --pgs 3 --project       # 3-PG: space sizes and a projection
    python benchmarks/bench_screen.py --pgs 1 --either-mg-on-output --cluster   # on a LocalCluster
    python benchmarks/bench_screen.py --mode-phase            # CPU per distinct mode: old, cold, warm cache
    python benchmarks/bench_screen.py --bound-phase --pgs 2 --links 1 --ratio 2 --clutches 4   # the class bounds
    python benchmarks/bench_screen.py --build-phase --pgs 3 --links 2 --ratio 2 --clutches 4 --part 3/1600

``--mode-phase`` times the mode phase alone on the distinct modes of
``make_screen_spec(2, layouts=(0, 1, 2, 3, 4))`` (466 modes) on ``--cycle``:
the 0.2 computation (``reference_mode_summary``), the current one without a
cache and with a cold cache (computed and saved), and a warm cache (read
back); CPU seconds per mode (``time.process_time``) and the ratios.

``--bound-phase`` builds the space's variant (modes from the mode cache) and
times the plain class bounds over each class's modes and over its keys' rows
(``bound.grouped_table``, what the screening does), checks they are equal,
and times the transition bound of the first 256 classes by bound.

``--build-phase`` times the space build (of ``--part I/N`` when given) as
the screening does it and with each state's key without a gear found again
for every design (the code before commit fe9facf), checks both give the
same designs, and times the keys' modes derived by the exact algebra and
read back from the key cache (CPU ms per key).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import tempfile
import time

from hevpg_modes.cycles.drive_cycle import load_cycle
from hevpg_modes.design.screening import build_space, make_screen_spec, screen
from hevpg_modes.design.screening.mode_store import ModeStore, summarise_and_store
from hevpg_modes.design.screening.modes_cache import (
    key_relations,
    reference_mode_summary,
    stored_summary,
    summarise_modes,
    summary_inputs,
)
from hevpg_modes.gears.state_keys import component_inertias


def _cpu(fn):
    t0 = time.process_time()
    out = fn()
    return out, time.process_time() - t0


def mode_phase(cycle_name: str, layouts=(0, 1, 2, 3, 4), grid="default", soc_final="sustain") -> dict:
    """CPU seconds per distinct mode of the mode phase: 0.2 path, current (no cache, cold cache), warm cache."""
    spec = make_screen_spec(2, layouts=layouts)
    space = build_space(spec)
    e = spec.enumeration
    _, found = key_relations(space.distinct_keys(), component_inertias(e.final_drive), e.max_dof)
    rks = sorted(found)
    modes = [found[rk] for rk in rks]
    cycles = [load_cycle(cycle_name)]
    pt, g, mus, demands = summary_inputs(cycles, grid, soc_final, None)
    cap = pt.battery.capacity_j
    summarise_modes(modes[:3], cycles, grid, soc_final, pt)  # warm the imports and the allocator
    old, t_old = _cpu(lambda: [[stored_summary(reference_mode_summary(m, pt, d, g, cap, mus)) for d in demands]
                               for m in modes])
    new, t_new = _cpu(lambda: summarise_modes(modes, cycles, grid, soc_final, pt))
    same = all((a.lagrangian <= b.lagrangian).all() and (a.feasible == b.feasible).all()
               and (a.max_charge == b.max_charge).all() for x, y in zip(new, old) for a, b in zip(x, y))
    with tempfile.TemporaryDirectory() as tmp:
        store = ModeStore(tmp, cycles, demands, g, mus, pt)
        _, t_cold = _cpu(lambda: summarise_and_store(modes, rks, cycles, grid, soc_final, pt, store))
        warm_store = ModeStore(tmp, cycles, demands, g, mus, pt)
        got, t_warm = _cpu(lambda: warm_store.load(rks))
        assert len(got) == len(rks)
    n = len(modes)
    per = {k: 1e3 * t / n for k, t in (("old", t_old), ("new", t_new), ("cold", t_cold), ("warm", t_warm))}
    return {"cycle": cycle_name, "layouts": list(layouts), "distinct_modes": n,
            "ms_per_mode": {k: round(v, 4) for k, v in per.items()},
            "ratio_old_over_new": round(per["old"] / per["new"], 2),
            "ratio_old_over_cold": round(per["old"] / per["cold"], 2),
            "ratio_old_over_warm": round(per["old"] / max(per["warm"], 1e-9), 1),
            "new_bounds_old_from_below": bool(same), "load_average": os.getloadavg()}


def bound_phase(spec, cycle_name: str) -> dict:
    """CPU seconds of the class bounds over the modes and over the keys' rows, and of the transition bounds."""
    import numpy as np

    from hevpg_modes.components.params import load_powertrain
    from hevpg_modes.design.objective import Objective
    from hevpg_modes.design.screening.bound import class_bounds, grouped_table, transition_bounds
    from hevpg_modes.design.screening.branch import prepare_variant
    from hevpg_modes.design.screening.runner import Runner
    from hevpg_modes.energy.dp.options import DPOptions

    pt = load_powertrain()
    soc0 = float(pt.initial_soc)
    var, t_variant = _cpu(lambda: prepare_variant(spec, [load_cycle(cycle_name)], Objective(), DPOptions(), pt,
                                                  Runner(None, False), None, 1, mode_cache="on"))
    by_modes, t_modes = _cpu(lambda: class_bounds(var.table, var.class_modes, pt.battery, soc0, "sustain"))
    row = {k: j for j, k in enumerate(var.key_modes)}
    class_keys = [sorted({row[k] for k in c.keys}) for c in var.space.classes]
    by_keys, t_keys = _cpu(lambda: class_bounds(grouped_table(var.table, list(var.key_modes.values())), class_keys,
                                                pt.battery, soc0, "sustain"))
    same = all(np.array_equal(getattr(by_modes, f), getattr(by_keys, f))
               for f in ("followable", "unmet_steps", "lower_bound", "soc_infeasible"))
    first = var.order[:256]
    _, t_tight = _cpu(lambda: transition_bounds(var.table, [var.class_modes[i] for i in first], var.output_speeds,
                                                var.transition_model))
    return {"classes": len(var.class_modes), "distinct_modes": var.table.n_modes,
            "keys_per_class": round(float(np.mean([len(k) for k in class_keys])), 2),
            "modes_per_class": round(float(np.mean([len(m) for m in var.class_modes])), 2),
            "variant_cpu_s": round(t_variant, 2), "bounds_over_modes_cpu_s": round(t_modes, 2),
            "bounds_over_keys_cpu_s": round(t_keys, 2), "ratio": round(t_modes / max(t_keys, 1e-9), 2),
            "same_bounds": bool(same), "transition_bound_ms_per_class": round(1e3 * t_tight / max(len(first), 1), 2),
            "load_average": os.getloadavg()}


def build_phase(spec, part: str | None) -> dict:
    """CPU of the space build (with each state's key without a gear found once per layout, and per design as
    before commit fe9facf) and of the keys' modes (derived, and read back from the key cache)."""
    from hevpg_modes.design.screening.mode_store import KeyStore
    from hevpg_modes.design.screening.space import _element_rows, _LayoutStates, space_part
    from hevpg_modes.gears.state_keys import column_space_key

    if part:
        index, count = (int(x) for x in part.split("/"))
        spec, _ = space_part(spec, index, count)
    memo = _LayoutStates.gear_idle

    def per_design(self, p, useful):  # the gear_idle of before commit fe9facf: every key again for every design
        return all(column_space_key(tuple(_element_rows(labels, self.spec.enumeration.ratios, self.n, p)[c]
                                          for c in comps)) == key for labels, comps, key in useful)

    space, t_memo = _cpu(lambda: build_space(spec))
    _LayoutStates.gear_idle = per_design
    try:
        before, t_before = _cpu(lambda: build_space(spec))
    finally:
        _LayoutStates.gear_idle = memo
    same = ([(d.name, d.idle_gears) for c in space.classes for d in c.members]
            == [(d.name, d.idle_gears) for c in before.classes for d in c.members])
    e = spec.enumeration
    keys = space.distinct_keys()
    inertias = component_inertias(e.final_drive)
    (rows, modes), t_derive = _cpu(lambda: key_relations(keys, inertias, e.max_dof))
    with tempfile.TemporaryDirectory() as tmp:
        KeyStore(tmp, inertias, e.max_dof).save(keys, rows, modes)
        back, t_read = _cpu(lambda: KeyStore(tmp, inertias, e.max_dof).load(keys))
    same_keys = len(back) == len(keys) and all(back[k][0] == r for k, r in zip(keys, rows))
    return {"part": part, "layouts": len(spec.layouts), "designs": space.n_designs, "distinct_keys": len(keys),
            "build_cpu_s": round(t_memo, 2), "build_cpu_s_before": round(t_before, 2),
            "build_ratio": round(t_before / max(t_memo, 1e-9), 2), "same_designs": bool(same),
            "key_ms_derived": round(1e3 * t_derive / len(keys), 3), "key_ms_from_cache": round(1e3 * t_read / len(keys), 3),
            "key_ratio": round(t_derive / max(t_read, 1e-9), 1), "same_keys": bool(same_keys),
            "load_average": os.getloadavg()}


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--pgs", type=int, default=2)
    p.add_argument("--either-mg-on-output", action="store_true")
    p.add_argument("--mg2-on-output", action="store_true")
    p.add_argument("--clutches", type=int, default=3)
    p.add_argument("--links", type=int, default=0)
    p.add_argument("--ratio", default=None, help="ring-to-sun ratios, as hevpg screen --ratio")
    p.add_argument("--cycle", default="us06")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--top", type=int, default=20)
    p.add_argument("--cluster", action="store_true", help="run on a dask LocalCluster of --workers workers")
    p.add_argument("--project", action="store_true", help="only build the space and project the run time")
    p.add_argument("--bound-phase", action="store_true",
                   help="time the class bounds over the modes and over the keys, and the transition bounds")
    p.add_argument("--mode-phase", action="store_true",
                   help="time the mode phase per distinct mode (0.2 path, cold and warm cache)")
    p.add_argument("--build-phase", action="store_true",
                   help="time the space build (now and per design as before) and the keys' modes (derived, cached)")
    p.add_argument("--part", default=None, help="I/N: one part of the space, as hevpg screen --part")
    args = p.parse_args()
    if args.mode_phase:
        print(json.dumps(mode_phase(args.cycle), indent=1))
        return
    spec = make_screen_spec(args.pgs, mg2_on_output=args.mg2_on_output, either_mg_on_output=args.either_mg_on_output,
                            max_clutches=args.clutches, links=args.links, ratio=args.ratio)
    if args.bound_phase:
        print(json.dumps(bound_phase(spec, args.cycle), indent=1))
        return
    if args.build_phase:
        print(json.dumps(build_phase(spec, args.part), indent=1))
        return
    t0 = time.perf_counter()
    if args.project:
        space = build_space(spec)
        out = {"designs": space.n_designs, "design_classes": len(space.classes), "distinct_keys": len(space.distinct_keys()),
               "space_s": time.perf_counter() - t0}
    else:
        if args.cluster:
            from dask.distributed import Client, LocalCluster

            with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cl, Client(cl) as client:
                res = screen(spec, [args.cycle], top=args.top, client=client, progress=True)
        else:
            res = screen(spec, [args.cycle], top=args.top, workers=args.workers, progress=True)
        c = dict(res.counts)
        c["share_pruned"] = 1.0 - c["dp_runs"] / max(c["design_classes"], 1)
        c["wall_s"] = time.perf_counter() - t0
        c["best"] = [(r["rank"], r["design"], r["total_fuel_g"], r["n_pgs_effective"]) for r in res.top(5)]
        out = c
    out["max_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
