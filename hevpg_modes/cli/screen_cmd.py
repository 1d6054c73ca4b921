"""``hevpg screen``: certified minimum-fuel ranking of every design of n PGs with at most K clutches."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from hevpg_modes.base.run_control import stop_on_signals
from hevpg_modes.cli.common import (
    add_cycle_argument,
    add_dp_options,
    add_layout_space_arguments,
    add_size_limit_arguments,
    check_out_dir,
    check_positive,
    dp_options_from_args,
    locks_output,
    log,
    print_json,
)
from hevpg_modes.constants import DEFAULT_CYCLE
from hevpg_modes.design.objective import Objective
from hevpg_modes.design.performance.requirements import parse_requirements_text
from hevpg_modes.design.screening import make_screen_spec, screen
from hevpg_modes.design.screening.mode_store import clear_mode_cache, resolve_mode_cache
from hevpg_modes.design.screening.references import rank_text
from hevpg_modes.design.screening.run import SCREEN_SOC_FINAL_OPTIONS, load_cycles
from hevpg_modes.design.screening.space import space_part
from hevpg_modes.design.sizing import size_screen, variant_grid
from hevpg_modes.errors import DPOptionError, OptionError
from hevpg_modes.io.outputs.merge import finished_part_values, finished_parts, part_folder_name
from hevpg_modes.io.outputs.screening import write_screen, write_sizing
from hevpg_modes.io.schemas import stamped

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``hevpg screen`` parser to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-command collection of the ``hevpg`` parser.
    """
    p = subparsers.add_parser(
        "screen",
        help="rank every design (layout + at most K clutches) by minimum fuel, with a certificate",
        description=(
            "Screen every design of N planetary gears (an enumerated layout plus at most K clutch candidates) "
            "by the DP's minimum fuel over the given cycles. Designs with the same operating modes are one class; "
            "a Lagrangian lower bound per class prunes the designs that cannot reach the top; the top rows equal "
            "those of a DP of every design. See docs/screening.md."
        ),
    )
    add_layout_space_arguments(p)
    p.add_argument("--clutches", type=int, default=3, help="at most K clutches per design (default 3)")
    p.add_argument("--disconnects", action="store_true",
                   help="also offer disconnect clutches (a component on its own shaft joined to its node)")
    p.add_argument("--ratio", default=None, help="ring-to-sun ratios, one or one per PG (default 2.6,2.63,2.7)")
    p.add_argument("--ratio-orders", choices=("canonical", "all"), default="canonical",
                   help="unequal ratios: each layout with its gears in the canonical order (default), or in every "
                        "order (all: up to n! times the layouts; docs/screening.md)")
    p.add_argument("--reach", default=None, help="only designs reaching these mode types, e.g. 'ev,input-split'")
    add_cycle_argument(p, repeatable=True)
    ranked = p.add_argument_group("what is ranked (docs/screening.md, 'The objective')")
    ranked.add_argument("--weights", default=None, help="weights of the cycles, e.g. 0.5,0.5 (default equal)")
    ranked.add_argument("--clutch-cost", type=float, default=0.0, metavar="G",
                        help="fuel-equivalent cost added per clutch of a design [g] (default 0: fuel only)")
    ranked.add_argument("--requirement-penalty", type=float, default=None, metavar="G",
                        help="with --require: add G grams per failed requirement instead of leaving the design out")
    p.add_argument("--top", type=int, default=20, help="certified top N rows (default 20)")
    p.add_argument("--top-per-group", type=int, default=1, metavar="K",
                   help="also certify the best K designs of each number of clutches (default 1; 0: off)")
    add_dp_options(p, ("soc_final", "grid", "transition_costs", "shift_cost_g"),
                   soc_final_choices=SCREEN_SOC_FINAL_OPTIONS)
    p.add_argument("--compare-with", default=None, metavar="FILE",
                   help="screen.json of the space with one gear fewer: the 'vs fewer' saving column")
    p.add_argument("--no-presets", action="store_true",
                   help="do not DP the bundled presets of the gear count (no 'vs presets' column)")
    p.add_argument("--rank-presets", action="store_true",
                   help="DP every design that could beat a preset, so that the presets' ranks are exact")
    p.add_argument("--rank-budget", type=int, default=None, metavar="N",
                   help="with --rank/--rank-presets: at most N DPs beyond the certified top (results on file are "
                        "free); a rank is then a certified interval (default: exact, however many DPs)")
    p.add_argument("--rank", nargs="+", default=None, metavar="FILE",
                   help="topology files (or preset names) to rank exactly in this space: each one's certified rank, "
                        "the best design, and what the best design has that it lacks")
    size = p.add_argument_group("sizing (docs/sizing.md): each option adds a design variable; values are a list "
                                "'2,2.6,3' or a range START:STOP:STEP")
    size.add_argument("--ratio-grid", default=None,
                      help="ring-to-sun ratios of every gear ('1.8:3.4:0.2'), or one set per gear separated by ';' "
                           "(manufacturable range 1.5-4.5)")
    size.add_argument("--final-drive", default=None, help="final-drive ratios, e.g. 3.2,3.95,4.5 (range 2-6)")
    size.add_argument("--mg1-scale", default=None, help="MG1 torque and power scale factors, e.g. 1,1.25")
    size.add_argument("--mg2-scale", default=None, help="MG2 torque and power scale factors, e.g. 1,1.25,1.5")
    size.add_argument("--engine-scale", default=None, help="engine power scale factors (ADVISOR linear scaling)")
    size.add_argument("--require", default=None, metavar="TEXT",
                      help="performance requirements, e.g. 'accel_0_100_s<=10,grade_pct@30kmh>=30,follow=us06'; "
                           "failing designs are listed with the failing figure")
    p.add_argument("--out", default=None, help="folder: results CSV, top topologies, plots (and resume files)")
    p.add_argument("--part", default=None, metavar="I/N",
                   help="screen part I of N of the space (every N-th layout) into OUT/part-I-of-N; "
                        "hevpg merge-parts OUT ranks the whole space (docs/screening.md, 'Spaces in parts')")
    p.add_argument("--mode-cache", default="on", metavar="DIR|off",
                   help="persistent cache of the per-mode summaries: 'on' (default: $HEVPG_CACHE_DIR/modes or "
                        "~/.cache/hevpg_modes/modes), a folder, or 'off' (docs/screening.md, 'Mode cache')")
    p.add_argument("--clear-mode-cache", action="store_true", help="empty the mode cache before the run")
    run_on = p.add_mutually_exclusive_group()
    run_on.add_argument("--workers", type=int, default=None, help="worker processes (default 1: this process)")
    run_on.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bars and no size/time estimate lines on stderr")
    add_size_limit_arguments(p, ("memory_gib",))
    p.set_defaults(func=run)


def _objective(args) -> Objective:
    """The :class:`Objective` of the command line (bad values named by their option)."""
    if args.requirement_penalty is not None and args.require is None:
        raise OptionError("--requirement-penalty applies only with --require; drop it or give --require")
    try:
        return Objective(weights=_weights(args.weights), clutch_cost_g=args.clutch_cost,
                         requirement_penalty_g=args.requirement_penalty)
    except DPOptionError as exc:
        text = str(exc).replace("clutch_cost_g", "--clutch-cost").replace("requirement_penalty_g", "--requirement-penalty")
        raise OptionError(text.replace("cycle weights", "--weights")) from exc


def _weights(text):
    if text is None:
        return None
    # every item counts: a weight skipped ('0.5,,0.5') would pair the others with the wrong cycles
    try:
        return [float(x) for x in text.split(",")]
    except ValueError as exc:
        raise OptionError(f"--weights must be numbers separated by commas, got {text!r}") from exc


def _client(address):
    try:
        from dask.distributed import Client  # lazy: Dask is the optional [cluster] extra
    except ImportError as exc:
        raise OptionError("--scheduler needs Dask distributed: pip install 'hevpg_modes[cluster]'") from exc
    try:
        return Client(address)
    except ValueError as exc:  # a malformed address ('notaurl': no port); an unreachable one is an OSError
        raise OptionError(f"--scheduler {address!r}: {exc}; give an address such as tcp://host:8786") from None


def _pct(value) -> str:
    return "-" if value is None else f"{value:+.2f}"


def _print_ranking_basis(res) -> None:
    """What the ranking minimises and under which DP options (a row's 'objective g' is its ranked value)."""
    if res.objective is not None and res.options is not None:
        o = res.options
        print(f"ranked by {res.objective.describe()} [g]; DP: soc-final {o.soc_final}, grid {o.grid_name}, "
              f"transition costs {o.transition_costs}, shift cost {o.shift_cost_g:g} g")


def _print_ranked(p: dict) -> None:
    """One ``--rank`` topology: its rank, the best design and what that design has that it lacks."""
    fuel = "-" if p["objective_g"] is None else f"{p['objective_g']:.2f} g"
    if not p["in_space"]:
        print(f"rank {p['name']}: {fuel} ({p['status']}), not in this space" + (f": {p['note']}" if p.get("note") else ""))
        return
    print(f"rank {p['name']}: {fuel} ({p['status']}), {rank_text(p)}"
          + f"; best {p['best_design']} {p['best_objective_g']:.2f} g")
    has = p["best_has"]
    if has is not None:
        print(f"  the best has mode types {has['mode_types_it_lacks'] or 'none'} that it lacks "
              f"(it has {has['mode_types_only_it_has'] or 'none'} the best lacks); clutches {has['clutches']['best']} "
              f"vs {has['clutches']['it']}, gears carrying torque {has['gears_carrying_torque']['best']} vs "
              f"{has['gears_carrying_torque']['it']}")


def _print_table(res) -> None:
    rows = res.top()
    names = res.cycles
    per_cycle = len(names) > 1
    head = (f"{'rank':>4} {'status':<10} {'fuel g':>9}" + "".join(f" {nm[:9]:>9}" for nm in names if per_cycle)
            + f" {'vs pre%':>7} {'vs n-1%':>7} {'gap %':>6} {'PGs':>3} {'cl':>2} {'short s':>7} {'types':<18}"
            " design (members)")
    print(f"{res.counts['designs']} designs, {res.counts['design_classes']} classes, "
          f"{res.counts['distinct_modes']} distinct modes, {res.counts['dp_runs']} DPs, "
          f"{res.counts['runtime_s']:.1f} s; cycles {', '.join(names)}")
    _print_ranking_basis(res)
    for p in res.presets:
        if not p["in_space"]:
            where = "not in this space" + (f": {p['note']}" if p.get("note") else "")
        else:
            where = rank_text(p) + ("" if p["rank_certified"] or p.get("rank_upper") is not None
                                    else " (--rank-presets: exact)")
        fuel = "-" if p["total_fuel_g"] is None else f"{p['total_fuel_g']:.2f} g"
        print(f"preset {p['name']}: {fuel} ({p['status']}), {where}")
    for p in res.ranked:
        _print_ranked(p)
    if res.fewer:
        print(f"best with {res.fewer['pgs']} PG(s): {res.fewer['total_fuel_g']:.2f} g ({res.fewer['design']})")
    for b in res.best_per_clutches():
        print(f"certified #{b['clutch_rank']} with {b['n_clutches']} clutch(es): rank {b['rank']}, "
              f"{b['objective_g']:.2f} g ({b['design']})")
    print(head)
    for r in rows:
        fuel = "-" if r["total_fuel_g"] is None else f"{r['total_fuel_g']:.2f}"
        cyc = ""
        if per_cycle:
            vals = [r["fuel_g_by_cycle"].get(nm) for nm in names]
            cyc = "".join(" " + ("-" if v is None else f"{v:.2f}").rjust(9) for v in vals)
        gap = "-" if r["gap_pct"] is None else f"{r['gap_pct']:.2f}"
        tie = "=" if r["tie_with_previous"] else " "
        types = ",".join(map(str, r["mode_types"]))
        print(f"{r['rank']:>4}{tie}{r['status']:<10} {fuel:>9}{cyc} {_pct(r.get('saving_vs_presets_pct')):>7} "
              f"{_pct(r.get('saving_vs_fewer_pct')):>7} {gap:>6} {r['n_pgs_effective']:>3} {r['n_clutches']:>2} "
              f"{r['shortfall_s']:>7.0f} {types:<18} {r['design']} ({r['n_members']})")


_SIZING_OPTIONS = ("ratio_grid", "final_drive", "mg1_scale", "mg2_scale", "engine_scale", "require")


def _sizing_requested(args) -> bool:
    return any(getattr(args, name) is not None for name in _SIZING_OPTIONS)


def _print_sizing(res) -> None:
    c = res.counts
    print(f"{c['variants']} variants, {c['designs']} designs, {c['design_classes']} classes, "
          f"{c['distinct_modes']} distinct modes, {c['dp_runs']} DPs, {c['pruned']} pruned, "
          f"{c['rejected']} rejected, {c['runtime_s']:.1f} s; cycles {', '.join(res.cycles)}")
    _print_ranking_basis(res)
    if res.require:
        print(f"requirements: {res.require}")
    print(f"{'rank':>4} {'status':<9} {'fuel g':>9} {'ratios':<14} {'fd':>5} {'mg1':>5} {'mg2':>5} {'eng':>5} "
          f"{'cost $':>7} {'mass kg':>7} {'PGs':>3} {'cl':>2} {'short s':>7} design / failing requirement")
    for r in res.top():
        fuel = "-" if r["total_fuel_g"] is None else f"{r['total_fuel_g']:.2f}"
        note = f"  FAILS {r['failed_requirements']}" if r["failed_requirements"] else ""
        print(f"{r['rank']:>4} {r['status']:<9} {fuel:>9} {'/'.join(r['ratios']):<14} {r['final_drive']:>5} "
              f"{r['mg1_scale']:>5g} {r['mg2_scale']:>5g} {r['engine_scale']:>5g} {r['cost_usd']:>7.0f} "
              f"{r['vehicle_mass_kg']:>7.1f} {r['n_pgs_effective']:>3} {r['n_clutches']:>2} {r['shortfall_s']:>7.0f} "
              f"{r['design']}{note}")


def _run_sizing(args, spec) -> int:
    """``hevpg screen`` with sizing options: one certified branch and bound over every variant."""

    if args.ratio_grid is not None and args.ratio is not None:
        raise OptionError("--ratio and --ratio-grid: give one of them (a grid of one value is a fixed ratio)")
    if args.compare_with or args.rank_presets or args.rank:
        raise OptionError("--compare-with, --rank-presets and --rank are options of the plain screening, not of sizing")
    variants = variant_grid(args.pgs, args.ratio_grid, args.final_drive, args.mg1_scale, args.mg2_scale,
                            args.engine_scale)
    if args.require is not None:

        parse_requirements_text(args.require)  # a bad text fails before any work
    client = _client(args.scheduler) if args.scheduler else None
    try:
        with stop_on_signals():
            res = size_screen(spec, args.cycle or [DEFAULT_CYCLE], variants, dp_options_from_args(args),
                              objective=_objective(args), top=args.top, workers=args.workers, client=client,
                              out_dir=args.out, progress=not args.no_progress and sys.stderr.isatty(),
                              require=args.require)
    finally:
        if client is not None:
            client.close()
    if args.out:

        written = write_sizing(res, args.out)
        log(f"wrote {len(written)} files to {args.out}")
    if args.json:
        print_json(stamped("sizing", res.to_json()))
    else:
        _print_sizing(res)
    return 0


def _parse_part(text: str) -> tuple[int, int]:
    """``I/N`` -> (I, N); the range is checked against the space (:func:`space_part`)."""
    left, sep, right = str(text).partition("/")
    try:
        if not sep:
            raise ValueError
        index, count = int(left), int(right)
    except ValueError:
        raise OptionError(f"--part must be I/N (part I of N, e.g. 3/20), got {text!r}") from None
    if count < 1 or not 1 <= index <= count:
        raise OptionError(f"--part {text}: I must be from 1 to N and N at least 1")
    return index, count


def run(args: argparse.Namespace) -> int:
    """Run ``hevpg screen`` (with ``--part I/N``, into ``OUT/part-I-of-N``, which is locked instead of ``OUT``).

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    int
        Exit code.
    """
    if getattr(args, "part", None) is not None:
        index, count = _parse_part(args.part)
        if _sizing_requested(args):
            raise OptionError("--part splits a plain screening; it does not take sizing options")
        if args.out is None:
            raise OptionError("--part needs --out DIR: the parts go to DIR/part-I-of-N, and hevpg merge-parts DIR "
                              "ranks them together")
        check_out_dir(args.out)
        args.part = (index, count)
        args.out = str(Path(args.out) / part_folder_name(index, count))
    return _run_screen(args)


def _prior(args: argparse.Namespace, part: dict, options, objective) -> tuple[dict[str, float], list[int]]:
    """The other finished parts' DP results and the parts used (:func:`finished_part_values`), each part used or
    skipped said on stderr."""
    reference = {"part": part, "dp_options": options.to_dict(), "objective": objective.to_dict(),
                 "cycles": [c.name for c in load_cycles(args.cycle or [DEFAULT_CYCLE])]}
    values, used, skipped = finished_part_values(Path(args.out).parent, part["index"], part["count"], reference)
    for line in skipped:
        log(f"prior: {line}: not used")
    if used:
        log(f"prior: the top rows of {len(used)} finished part(s) of this run prune this part too "
            f"(docs/screening.md, 'Spaces in parts')")
    return values, used


def _part_progress(part: dict, root: Path, wall_s: float) -> str:
    """The line after a part: its layouts, the parts finished so far and, at this part's wall time, the time left."""
    count = part["count"]
    left = count - len(finished_parts(root, count))
    text = (f"part {part['index']} of {count}: {part['layouts']:,} of {part['layouts_of_space']:,} layouts; "
            f"{count - left} of {count} parts finished in {root}")
    if left:
        return (text + f"; at this part's {wall_s / 60:.1f} min, the {left} left take about "
                f"{left * wall_s / 3600:.1f} h one after another; when every part has run, hevpg merge-parts "
                f"{root} ranks the whole space")
    return text + f": hevpg merge-parts {root} ranks the whole space"


@locks_output
def _run_screen(args: argparse.Namespace) -> int:
    """``hevpg screen`` inside its locked ``--out``."""
    t0 = time.perf_counter()

    check_positive(args.workers, "--workers")
    check_positive(args.top, "--top", allow_none=False)
    check_positive(args.top_per_group, "--top-per-group", allow_none=False, minimum=0)
    check_positive(args.rank_budget, "--rank-budget", minimum=0)
    if args.rank_budget is not None and not (args.rank or args.rank_presets):
        raise OptionError("--rank-budget limits the DPs of --rank / --rank-presets; add one of them or drop it")
    check_out_dir(args.out)
    spec = make_screen_spec(args.pgs, mg2_on_output=args.mg2_on_output, either_mg_on_output=args.either_mg_on_output,
                            links=args.links, ratio=args.ratio, max_clutches=args.clutches,
                            disconnects=args.disconnects, reach=args.reach, ratio_orders=args.ratio_orders)
    part = None
    if getattr(args, "part", None) is not None:
        whole = spec
        spec, n_layouts = space_part(spec, *args.part)
        part = {"index": args.part[0], "count": args.part[1], "layouts": len(spec.layouts),
                "layouts_of_space": n_layouts, "top": args.top, "top_per_group": args.top_per_group,
                "space": repr(whole)}
    if _sizing_requested(args):
        return _run_sizing(args, spec)
    cache_dir = resolve_mode_cache(args.mode_cache)
    if cache_dir is not None and cache_dir.exists() and not cache_dir.is_dir():
        raise OptionError(f"--mode-cache {args.mode_cache}: not a folder (give a folder, 'on' or 'off')")
    if args.clear_mode_cache and cache_dir is not None:
        log(f"mode cache: removed {clear_mode_cache(cache_dir)} files")
    options, objective = dp_options_from_args(args), _objective(args)
    prior = None
    if part is not None:
        prior, part["prior_parts"] = _prior(args, part, options, objective)
    client = _client(args.scheduler) if args.scheduler else None
    # One run per --out folder (a lock), and SIGTERM/SIGINT stop the workers too: the
    # folder then keeps every evaluated class, and the same command resumes.
    try:
        with stop_on_signals():
            res = screen(spec, args.cycle or [DEFAULT_CYCLE], options,
                         objective=objective, top=args.top, workers=args.workers, client=client,
                         out_dir=args.out, progress=not args.no_progress and sys.stderr.isatty(),
                         presets=not args.no_presets, compare_with=args.compare_with,
                         rank_presets=args.rank_presets, rank=args.rank or (), top_per_group=args.top_per_group,
                         rank_budget=args.rank_budget, mode_cache=args.mode_cache,
                         log=None if args.no_progress else log, prior=prior)
    finally:
        if client is not None:
            client.close()
    res.part = part
    if args.out:

        written = write_screen(res, args.out)
        log(f"wrote {len(written)} files to {args.out}")
    if part is not None:
        log(_part_progress(part, Path(args.out).parent, time.perf_counter() - t0))
    if args.json:
        # details: the saving columns, mode types, presets and ties the table shows
        print_json(stamped("screen", res.to_json(details=True)))
    else:
        _print_table(res)
    return 0
