"""Every sub-command module of the CLI (hevpg_modes.cli.*_cmd): its parser, its option checks, its run on a short case.

Each module's ``register`` adds one parser whose ``func`` is the module's ``run``; ``run`` returns the exit
code and prints JSON that is the library's own result.  The end-to-end runs through ``hevpg_modes.cli.main``
are in the layer tests (tests/energy/test_dp.py, tests/simulation/test_simulate.py, ...).
"""

import argparse
import json
import pathlib

import pytest

from hevpg_modes.cli import (
    SUBCOMMAND_MODULES,
    build_parser,
    compare_cmd,
    cycles_cmd,
    dp_cmd,
    draw_cmd,
    enumerate_cmd,
    maps_cmd,
    merge_parts_cmd,
    modes_cmd,
    nlp_cmd,
    performance_cmd,
    report_cmd,
    screen_cmd,
    simulate_cmd,
)
from hevpg_modes.cli.common import merge_topology_argument
from hevpg_modes.cycles.drive_cycle import list_cycles, load_cycle
from hevpg_modes.errors import InputFileError, OptionError

MODULES = {"compare": compare_cmd, "cycles": cycles_cmd, "dp": dp_cmd, "draw": draw_cmd, "enumerate": enumerate_cmd, "maps": maps_cmd,
           "modes": modes_cmd, "nlp": nlp_cmd, "performance": performance_cmd, "screen": screen_cmd,
           "simulate": simulate_cmd, "report": report_cmd, "merge_parts": merge_parts_cmd}
#: The fewest arguments each command parses with.
MINIMAL = {"compare": [], "cycles": [], "dp": ["--topology", "1PG-1"], "draw": ["1PG-1"], "enumerate": ["--pgs", "1", "--mg2-on-output"],
           "maps": [], "modes": ["1PG-1"], "nlp": ["--topology", "1PG-1"], "performance": ["--topology", "1PG-1"],
           "screen": ["--pgs", "1", "--mg2-on-output"], "simulate": ["--topology", "1PG-1"],
           "report": ["DIR"], "merge_parts": ["DIR"]}


def _parse(name, argv):
    parser = argparse.ArgumentParser(prog="hevpg")
    MODULES[name].register(parser.add_subparsers(dest="command"))
    args = parser.parse_args([name.replace("_", "-"), *argv])  # merge_parts_cmd: hevpg merge-parts
    merge_topology_argument(args)  # as main() does: the topology by position or by --topology
    return args


def test_every_command_module_is_listed_once():
    assert sorted(SUBCOMMAND_MODULES) == sorted(MODULES)
    choices = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)).choices
    assert list(choices) == [n.replace("_", "-") for n in SUBCOMMAND_MODULES]  # `hevpg --help` order


@pytest.mark.parametrize("name", sorted(MODULES))
def test_register_adds_a_parser_that_runs_the_modules_run(name):
    args = _parse(name, MINIMAL[name])
    assert args.command == name.replace("_", "-") and args.func is MODULES[name].run


@pytest.mark.parametrize("name", sorted(MODULES))
def test_help_exits_cleanly(name, capsys):
    with pytest.raises(SystemExit) as caught:
        _parse(name, ["--help"])
    assert caught.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: hevpg {name.replace('_', '-')}")


@pytest.mark.parametrize("argv, error, match", [
    (["--topology", "1PG-1", "--soc-final", "free", "--soc-target", "0.7"], OptionError, "--soc-target applies only"),
    (["--topology", "1PG-1", "--repeat", "0"], OptionError, "--repeat must be >= 1"),
    (["--topology", "no/such/file.yaml"], InputFileError, "--topology"),
])
def test_dp_options_are_checked_before_any_work(argv, error, match):
    with pytest.raises(error, match=match):
        dp_cmd.check_options(_parse("dp", argv))


def test_performance_options_are_checked_and_requirements_parsed():
    reqs = performance_cmd.check_options(_parse("performance", ["--topology", "1PG-1", "--require",
                                                                "accel_0_100_s<=12"]))
    assert [r.text for r in reqs] == ["accel_0_100_s<=12"]
    with pytest.raises(OptionError, match="--grade-speed"):
        performance_cmd.check_options(_parse("performance", ["--topology", "1PG-1", "--grade-speed", "400"]))
    with pytest.raises(OptionError, match="empty cycle name"):
        performance_cmd.check_options(_parse("performance", ["--topology", "1PG-1", "--follow", "us06,,udds"]))


@pytest.mark.parametrize("argv, match", [
    (["--topology", "1PG-1", "--dt", "0"], "--dt must be a positive"),
    (["--topology", "1PG-1", "--out-every", "1"], "--out-every applies only"),
    (["--topology", "1PG-1", "--policy", "rule", "--dp-shift-cost", "0.1"], "--dp-shift-cost applies only"),
    (["--all", "--policy", "rule"], "--all simulates every preset"),
])
def test_simulate_options_are_checked_before_any_work(argv, match):
    with pytest.raises(OptionError, match=match):
        simulate_cmd.check_options(_parse("simulate", argv))


def test_simulate_needs_exactly_one_of_topology_and_all(capsys):
    with pytest.raises(SystemExit) as caught:
        simulate_cmd.check_options(_parse("simulate", ["--topology", "1PG-1", "--all"]))
    assert caught.value.code == 2 and "not both" in capsys.readouterr().err


def test_cycles_run_lists_the_bundled_cycles(capsys):
    assert cycles_cmd.run(_parse("cycles", ["--json"])) == 0
    rows = json.loads(capsys.readouterr().out)["cycles"]
    assert [r["name"] for r in rows] == [load_cycle(n).name for n in list_cycles()]
    us06 = next(r for r in rows if r["name"].lower() == "us06")
    assert us06["duration_s"] == pytest.approx(600.0)


def test_modes_run_gives_one_entry_per_clutch_subset(capsys):
    from hevpg_modes.gears.classify import classify_topology
    from hevpg_modes.gears.topology import load_topology

    assert modes_cmd.run(_parse("modes", ["1PG-1", "--json"])) == 0
    data = json.loads(capsys.readouterr().out)
    topology = load_topology("1PG-1")
    assert data["topology"] == "1PG-1"
    classes = classify_topology(topology)
    assert len(data["states"]) == 2 ** len(topology.clutches) == len(classes.states)
    assert [s["mode_type"] for s in data["states"]] == [s.mode_type for s in classes.states]


def test_enumerate_run_summarises_the_enumeration(capsys):
    from hevpg_modes.layouts.enumeration import make_spec, run_enumeration

    assert enumerate_cmd.run(_parse("enumerate", MINIMAL["enumerate"] + ["--json", "--no-progress", "--workers",
                                                                          "1"])) == 0
    data = json.loads(capsys.readouterr().out)
    summary = run_enumeration(make_spec(1, mg2_on_output=True)).summary()
    assert data["states"] == summary["states"] and data["by_status"] == summary["by_status"]


def test_dp_run_prints_the_dps_totals(capsys, short_csv):
    from hevpg_modes.energy.dp import run_dp

    assert dp_cmd.run(_parse("dp", ["--topology", "1PG-1", "--cycle", str(short_csv), "--json"])) == 0
    totals = json.loads(capsys.readouterr().out)
    direct = run_dp("1PG-1", load_cycle(str(short_csv)))
    assert totals["total_fuel_g"] == pytest.approx(direct.totals["total_fuel_g"], rel=1e-12)


def test_compare_run_without_simulation(capsys, short_csv, tmp_path):
    assert compare_cmd.run(_parse("compare", ["--topologies", "1PG-1", "2PG-1", "--cycle", str(short_csv), "--no-sim",
                                              "--json"])) == 0
    data = json.loads(capsys.readouterr().out)
    assert [r["topology"] for r in data["results"]] == ["1PG-1", "2PG-1"]


def test_simulate_run_has_every_json_key(capsys, short_csv):
    assert simulate_cmd.run(_parse("simulate", ["--topology", "1PG-1", "--cycle", str(short_csv), "--policy", "rule",
                                                "--dt", "0.02", "--json"])) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(simulate_cmd.JSON_KEYS) <= set(data)


def test_screen_run_ranks_the_top_designs(capsys, short_csv):
    assert screen_cmd.run(_parse("screen", MINIMAL["screen"] + ["--cycle", str(short_csv), "--top", "2", "--json",
                                                                "--no-progress"])) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert [r["rank"] for r in rows] == [1, 2] and rows[0]["total_fuel_g"] <= rows[1]["total_fuel_g"]


def test_performance_run_prints_the_figures(capsys):
    from hevpg_modes.design.performance.metrics import performance_figures

    assert performance_cmd.run(_parse("performance", ["--topology", "1PG-1", "--follow", "none", "--json"])) == 0
    data = json.loads(capsys.readouterr().out)
    figures = performance_figures("1PG-1", follow_cycles=())
    assert data["accel_0_100_s"] == pytest.approx(figures.accel_0_100_s)


def test_maps_run_writes_and_lists_the_component_plots(tmp_path, capsys, short_csv):
    out = tmp_path / "maps"
    argv = ["--out", str(out), "--cycle", str(short_csv), "--no-thesis-quintic", "--json"]
    assert maps_cmd.run(_parse("maps", argv)) == 0
    listed = json.loads(capsys.readouterr().out)
    assert sorted(pathlib.Path(f).name for f in listed["files"]) == sorted(p.name for p in out.glob("*.png"))
    assert {"engine_map.png", "mg1_map.png", "mg2_map.png"} <= {p.name for p in out.glob("*.png")}


def test_nlp_parser_defaults():
    args = _parse("nlp", ["--topology", "1PG-1"])
    assert (args.init, args.relaxation, args.slices, args.soc_final) == ("dp", "penalty", 300, "sustain")
