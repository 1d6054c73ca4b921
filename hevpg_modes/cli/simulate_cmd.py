"""``hevpg simulate``: forward closed-loop simulation of a topology under a policy (the thesis's SIL check)."""

from __future__ import annotations

import argparse

from ..outputs.simulation import write_all_table, write_simulation
from .common import Progress, log, out_dir, print_json, print_key_values

#: Keys of ``--json`` (every one of them is always present).
JSON_KEYS = ("topology", "cycle", "policy", "dt_s", "speed_rms_kmh", "speed_max_error_kmh",
             "speed_rms_followable_kmh", "speed_max_error_followable_kmh", "followable_fraction", "shortfall_s",
             "torque_tracking_rms_nm", "torque_vs_policy_rms_nm", "engine_fuel_g", "equivalent_fuel_g",
             "total_fuel_g", "soc_final", "clutch_events", "aborted_synchronisations", "mode_changes",
             "engine_starts", "max_clutch_speed_jump_rad_s", "max_vehicle_speed_jump_kmh",
             "wheel_energy_demanded_kj", "wheel_energy_missed_kj", "energy_balance_closure", "runtime_s")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="forward closed-loop simulation (driver, supervisor, inner controllers, clutches, gearbox)",
        description="Drive a cycle with a PI driver, a supervisory controller holding a policy (the DP "
        "result as a time-indexed table, as in the thesis's SIL check, or as a state-feedback map), "
        "inner controllers for engine, MG1 and MG2, clutch synchronisation, and the gearbox dynamics "
        "A w' = T with the thesis's inertias (see docs/simulation.md). --all runs the five presets beside "
        "the DP and the thesis's Table 4.1.",
    )
    p.add_argument("--topology", default=None, help="preset name (see `hevpg modes --list`) or a YAML/JSON file")
    p.add_argument("--all", action="store_true", help="the five thesis presets beside the DP and Table 4.1")
    p.add_argument("--cycle", default="us06", help="bundled cycle name or CSV file (default: us06)")
    p.add_argument("--policy", default="dp", metavar="FILE|dp|rule",
                   help="dp: run `hevpg dp` first (default); rule: a simple EV/split rule; FILE: a policy CSV "
                   "(e.g. written by `hevpg dp --out`)")
    p.add_argument("--supervisor", default="table", choices=("table", "feedback"),
                   help="table: time-indexed lookup table (thesis, default); feedback: map of speed, torque "
                   "demand and SoC")
    p.add_argument("--dt", type=float, default=0.01, metavar="S", help="integration step [s] (default 0.01)")
    p.add_argument("--dp-shift-cost", type=float, default=None, metavar="G",
                   help="with --policy dp: cost per mode change given to the DP [g] (default 1.0, see docs)")
    p.add_argument("--vehicle", default=None, metavar="FILE", help="vehicle YAML file (default: thesis vehicle)")
    p.add_argument("--json", action="store_true", help="print the summary (or the --all table) as JSON on stdout")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write the time series (CSV), clutch events, summary JSON and plots into DIR")
    p.add_argument("--out-every", type=float, default=0.1, metavar="S",
                   help="time step of the written time series [s] (default 0.1; 0 = every step)")
    p.add_argument("--no-plots", action="store_true", help="with --out: skip the PNG plots")
    p.set_defaults(func=run)


def _config(args):
    from ..simulation import SimConfig

    return SimConfig(dt_s=args.dt)


def run(args: argparse.Namespace) -> int:
    from ..simulation import DEFAULT_DP_SHIFT_COST_G

    if args.all == bool(args.topology):
        raise SystemExit("hevpg simulate: error: give --topology T or --all (not both)")
    if not args.dt > 0:
        raise SystemExit(f"hevpg simulate: error: --dt must be > 0, got {args.dt}")
    shift_cost = DEFAULT_DP_SHIFT_COST_G if args.dp_shift_cost is None else args.dp_shift_cost
    if args.all:
        return _run_all(args, shift_cost)
    return _run_one(args, shift_cost)


def _run_one(args, shift_cost: float) -> int:
    from ..components.params import load_powertrain
    from ..simulation import run_simulation

    powertrain = load_powertrain(args.vehicle)
    config = _config(args)
    log(f"hevpg simulate: {args.topology} on {args.cycle}, policy {args.policy} ({args.supervisor}), "
        f"dt {args.dt} s ...")
    bar = Progress(100, "simulate", enabled=not args.json)
    state = {"done": 0}

    def progress(fraction):
        step = int(fraction * 100)
        if step > state["done"]:
            bar.update(step - state["done"])
            state["done"] = step

    result, dp = run_simulation(args.topology, args.cycle, args.policy, args.supervisor, powertrain, config,
                                shift_cost, progress=progress)
    bar.close()
    summary = result.to_dict()
    folder = out_dir(args.out)
    if folder is not None:
        stem = f"sim_{summary['topology']}_{summary['cycle']}_{summary['policy']}"
        every = None if args.out_every <= 0 else args.out_every
        files = write_simulation(result, folder, stem, every, dp)
        if not args.no_plots:
            from ..plots.sim_plots import plot_sim_result

            files += plot_sim_result(result, folder, stem)
        for path in files:
            log(f"wrote {path}")
    if args.json:
        print_json(summary)
        return 0
    print(f"{summary['topology']} on {summary['cycle']}: policy {args.policy}, {summary['policy']} supervisor, "
          f"dt {summary['dt_s']} s")
    print_key_values(summary, JSON_KEYS[4:], width=34)
    for key in ("dp_total_fuel_g", "dp_soc_final", "fuel_vs_dp_percent"):
        if key in summary:
            print(f"  {key:<34} {summary[key]:.4g}")
    return 0


def _run_all(args, shift_cost: float) -> int:
    from ..components.params import load_powertrain
    from ..simulation import format_all_table, simulate_all

    powertrain = load_powertrain(args.vehicle)
    table, results = simulate_all(args.cycle, None, args.supervisor, powertrain, _config(args), shift_cost, log=log)
    folder = out_dir(args.out)
    if folder is not None:
        path = write_all_table(table, folder, args.cycle, args.supervisor)
        log(f"wrote {path}")
        if not args.no_plots:
            from ..plots.sim_plots import plot_speed_tracking

            for name, res in results.items():
                log(f"wrote {plot_speed_tracking(res, folder / f'sim_{name}_{args.cycle}_speed.png')}")
    if args.json:
        print_json({"cycle": args.cycle, "supervisor": args.supervisor, "dp_shift_cost_g": shift_cost,
                    "rows": table.to_dict(orient="records")})
        return 0
    print(format_all_table(table))
    return 0
