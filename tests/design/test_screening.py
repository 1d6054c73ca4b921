"""hevpg screen: certified top-k against brute force, classes, idle gears, flagged rows, resume, executors."""

from __future__ import annotations

import json
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from hevpg_modes.cycles.drive_cycle import DriveCycle, load_cycle
from hevpg_modes.design.screening import build_space, make_screen_spec, screen
from hevpg_modes.design.screening.modes_cache import key_modes, relation_key
from hevpg_modes.design.screening.run import dp_design
from hevpg_modes.energy.dp.options import DPOptions
from hevpg_modes.energy.operating_modes import modes_for
from hevpg_modes.errors import EnumerationError
from hevpg_modes.gears.state_keys import component_inertias
from hevpg_modes.layouts.layout import Layout, canonical_layout, unique_layouts


@pytest.fixture(scope="module")
def short_cycle():
    """The first 60 s of US06 (the hard launch to 100 km/h and the start of the cruise): a second per DP.

    (It was 100 s; 60 s keeps every check meaningful -- 16 of the 48 1-PG designs sustain their SoC,
    8 DP runs certify the top 6 -- at half the cost of the brute-force DPs.)
    """
    us06 = load_cycle("us06")
    return DriveCycle("us06-60", us06.time_s[:61], us06.speed_m_s[:61])


def _brute_force(spec, cycle):
    """DP of every design (every member of every class): totals of the ok ones, sorted."""
    space = build_space(spec)
    totals = []
    for cls in space.classes:
        for d in cls.members:
            r = dp_design(d, spec.enumeration.ratios, [cycle], DPOptions())
            if r["status"] == "ok":
                totals.append((r["fuel_g_by_cycle"][cycle.name], d.name))
    return sorted(totals)


@pytest.mark.parametrize("kwargs", [dict(n_pgs=1, mg2_on_output=True),
                                    dict(n_pgs=2, layouts=(0, 57, 120), max_clutches=1)])
def test_certified_top_k_equals_brute_force(short_cycle, kwargs):
    # the first 30 s (the launch): the brute force DPs every design, 30 s of them cost half of 60 s
    short_cycle = DriveCycle("us06-30", short_cycle.time_s[:31], short_cycle.speed_m_s[:31])
    spec = make_screen_spec(**kwargs)
    k = 6
    res = screen(spec, [short_cycle], top=k)
    brute = _brute_force(spec, short_cycle)
    got = [r for r in res.top(k) if r["status"] == "ok"]
    assert len(got) == min(k, len(brute))
    np.testing.assert_allclose([r["total_fuel_g"] for r in got], [b[0] for b in brute[:k]], rtol=1e-9)
    # each reported design is one of the brute-force designs with that fuel
    for r in got:
        assert any(abs(f - r["total_fuel_g"]) < 1e-6 and name in r["members"] for f, name in brute)
    assert res.counts["dp_runs"] < res.counts["design_classes"]  # something was pruned


def test_certified_top_k_with_physical_transition_costs(short_cycle):
    """With the DP's transition costs on, the bounds (which leave them out) still certify the top k."""
    spec = make_screen_spec(1, mg2_on_output=True)
    k = 4
    short_cycle = DriveCycle("us06-30", short_cycle.time_s[:31], short_cycle.speed_m_s[:31])  # the launch
    res = screen(spec, [short_cycle], top=k)  # the default: the DP's physical transition costs
    off = screen(spec, [short_cycle], top=k, transition_costs="off")
    brute = []
    for cls in build_space(spec).classes:
        r = dp_design(cls.representative, spec.enumeration.ratios, [short_cycle], DPOptions())
        if r["status"] == "ok":
            brute.append(r["fuel_g_by_cycle"][short_cycle.name])
    got = [r["total_fuel_g"] for r in res.top(k) if r["status"] == "ok"]
    np.testing.assert_allclose(got, sorted(brute)[:k], rtol=1e-9)
    # pricing the transitions costs fuel, and the bound, which prices them from below, lies further below the DP
    assert got[0] > off.top(1)[0]["total_fuel_g"]

    def median_gap(r):
        return np.median([(x["total_fuel_g"] - x["lower_bound_g"]) / x["total_fuel_g"] for x in r.rows
                          if x["evaluated"] and x["status"] == "ok"])

    assert median_gap(res) > median_gap(off) > 0


def test_class_members_have_identical_results_and_modes(short_cycle):
    spec = make_screen_spec(1, mg2_on_output=True, disconnects=True)
    space = build_space(spec)
    inertias = component_inertias()
    multi = [c for c in space.classes if len(c.members) > 1]
    assert multi
    for cls in multi[:3]:
        fuels = [dp_design(m, spec.enumeration.ratios, [short_cycle], DPOptions())["fuel_g_by_cycle"]
                 [short_cycle.name] for m in cls.members[:3]]
        assert np.ptp(fuels) < 1e-6
    # the modes built from the keys are the modes run_dp builds from the topology
    for cls in space.classes[::17]:
        ours = {relation_key(m) for k in cls.keys for m in key_modes(k, inertias, 3)}
        theirs = {relation_key(m) for m in modes_for(cls.representative.to_topology())}
        assert ours == theirs


def test_idle_gear_design_detected():
    spec = make_screen_spec(2, max_clutches=1, layouts=(0,))
    space = build_space(spec)
    idle = [d for c in space.classes for d in c.members if d.idle_gears]
    assert idle
    # a design with an idle gear has the kinematics of a 1-PG design: its class says so
    row_classes = [c for c in space.classes if any(m.idle_gears for m in c.members)]
    assert all(min(2 - m.idle_gears for m in c.members) == 1 for c in row_classes)


def test_flagged_rows_and_run_completes():
    # a hard 10 s launch to 100 km/h: most designs fall short; the run still completes
    t = np.arange(0, 41.0)
    v = np.minimum(t * 2.8, 28.0)
    cycle = DriveCycle("launch", t, v)
    res = screen(make_screen_spec(1, either_mg_on_output=True), [cycle], top=3)
    statuses = {r["status"] for r in res.rows}
    assert "shortfall" in statuses
    short = [r for r in res.rows if r["status"] == "shortfall"]
    assert all(r["shortfall_s"] > 0 for r in short)
    ranks = [r["rank"] for r in res.rows]
    assert ranks == list(range(1, len(ranks) + 1))
    ok_first = [r["status"] for r in res.rows]
    assert ok_first == sorted(ok_first, key={"ok": 0, "shortfall": 1, "infeasible": 2}.get)


def test_infeasible_design_is_a_row(short_cycle, monkeypatch):
    import hevpg_modes.design.screening.tasks as tasks
    from hevpg_modes.errors import InfeasibleCycleError

    real = tasks.run_dp
    calls = []

    def fake(topology, cycle, *a, **kw):
        calls.append(topology.name)
        if len(calls) == 1:  # the first class evaluated cannot sustain its SoC
            raise InfeasibleCycleError("the SoC constraints cannot be met")
        return real(topology, cycle, *a, **kw)

    monkeypatch.setattr(tasks, "run_dp", fake)
    res = screen(make_screen_spec(1, mg2_on_output=True), [short_cycle], top=3)
    bad = [r for r in res.rows if r["status"] == "infeasible" and r["evaluated"]]
    assert len(bad) == 1 and bad[0]["total_fuel_g"] is None
    assert res.rows[bad[0]["rank"] - 1] is bad[0] and bad[0]["rank"] > 3
    assert [r["status"] for r in res.top(3)] == ["ok"] * 3


def test_resume_gives_identical_rows(tmp_path, short_cycle):
    spec = make_screen_spec(1, mg2_on_output=True)
    first = screen(spec, [short_cycle], top=4, out_dir=tmp_path)
    store = next(tmp_path.glob(".screen-*"))
    lines = (store / "classes.jsonl").read_text().splitlines()
    # an interrupted run: only the first two evaluated classes were written, the last line torn
    (store / "classes.jsonl").write_text("\n".join(lines[:2]) + "\n" + lines[2][:20])
    second = screen(spec, [short_cycle], top=4, out_dir=tmp_path)
    strip = [{k: v for k, v in r.items() if k != "time_per_mode_type_s"} for r in first.to_json()["rows"]]
    assert [{k: v for k, v in r.items() if k != "time_per_mode_type_s"} for r in second.to_json()["rows"]] == strip


def test_local_cluster_equals_process_pool(short_cycle):
    distributed = pytest.importorskip("dask.distributed")
    # the identity of the two executors' rows needs no long cycle: the cluster's start-up is the cost
    short_cycle = DriveCycle("us06-20", short_cycle.time_s[:21], short_cycle.speed_m_s[:21])
    spec = make_screen_spec(1, mg2_on_output=True)
    with ProcessPoolExecutor(2) as pool:
        a = screen(spec, [short_cycle], top=4, executor=pool)
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cl:
        with distributed.Client(cl) as client:
            b = screen(spec, [short_cycle], top=4, client=client)
    assert a.to_json()["rows"] == b.to_json()["rows"]


def test_preset_1pg1_class_found_with_its_fuel(short_cycle):
    from hevpg_modes.energy.dp import run_dp

    # the first 40 s (a hard launch); --rank-presets DPs only the classes that could beat the preset
    short_cycle = DriveCycle("us06-40", short_cycle.time_s[:41], short_cycle.speed_m_s[:41])

    spec = make_screen_spec(1, mg2_on_output=True, disconnects=True)
    res = screen(spec, [short_cycle], top=3, rank_presets=True)
    preset = run_dp("1PG-1", short_cycle)  # run_dp's defaults are the screening's
    (found,) = [p for p in res.presets if p["name"] == "1PG-1"]
    assert found["in_space"] and found["rank_certified"]
    assert found["total_fuel_g"] == pytest.approx(preset.totals["total_fuel_g"], rel=1e-9)
    # its class is the one with the preset's operating modes, and its DP gives the preset's fuel
    inertias = component_inertias()
    want = {relation_key(m) for m in modes_for("1PG-1")}
    hits = [r for r in res.rows
            if {relation_key(m) for k in res.space.classes[r["_index"]].keys for m in key_modes(k, inertias, 3)} == want]
    assert len(hits) == 1 and hits[0]["design"] == found["design"]
    assert hits[0]["status"] == "ok"
    assert hits[0]["total_fuel_g"] == pytest.approx(preset.totals["total_fuel_g"], rel=1e-6)


def test_cli_json(short_cycle, tmp_path, capsys):
    from hevpg_modes.cli import main

    path = tmp_path / "c.csv"
    short_cycle.to_frame().to_csv(path, index=False)
    code = main(["screen", "--pgs", "1", "--mg2-on-output", "--cycle", str(path), "--top", "3", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["dp_options"] == DPOptions().to_dict()
    # --json is screen.json's object: the details the table shows (presets, savings, mode types, ties) included
    assert set(out) == {"schema_version", "dp_options", "objective", "pgs", "max_clutches", "cycles", "designs",
                        "design_classes", "distinct_modes", "dp_runs", "runtime_s", "rows", "weights", "soc_final",
                        "presets", "fewer", "best_per_clutches"}
    assert len(out["rows"]) == 3 and out["rows"][0]["rank"] == 1
    assert set(out["rows"][0]) == {"rank", "class_id", "design", "members", "n_pgs_effective", "idle_gears", "n_clutches", "status",
                                   "total_fuel_g", "objective_g", "fuel_g_by_cycle", "shortfall_s", "missed_wheel_energy_kj", "gap_pct",
                                   "topology", "saving_vs_presets_pct", "saving_vs_fewer_pct", "mode_types",
                                   "time_per_mode_type_s", "lower_bound_g", "tie_with_previous", "certificate"}


def test_mode_summary_equals_the_candidates_the_dp_uses(short_cycle):
    from hevpg_modes.components.params import load_powertrain
    from hevpg_modes.design.screening.modes_cache import mode_summary
    from hevpg_modes.energy.candidates import generate_candidates, resolve_grid, step_demand

    pt = load_powertrain()
    grid = resolve_grid("default")
    demand = step_demand(short_cycle, pt)
    modes = modes_for("1PG-1")
    cands = generate_candidates(modes, pt, demand, grid)
    at_demand = cands.info.delivered_target_nm == demand.output_torque_demand_nm
    assert at_demand.any()
    mus = np.array([0.5, 2.0, 7.0])
    dt, cap = float(demand.dt_s), pt.battery.capacity_j
    for mode, mc in zip(modes, cands.modes):
        s = mode_summary(mode, pt, demand, grid, cap, mus, chunk_points=20_000)  # small chunks: many reduceat folds
        fuel, power = mc.data["fuel_rate_g_s"], mc.data["battery_power_w"]
        finite = np.isfinite(fuel)
        dsoc = np.where(finite, -power * (dt / cap), 0.0)
        cost = np.where(finite, fuel * dt, np.inf)
        for j, mu in enumerate(mus):
            np.testing.assert_array_equal(s.lagrangian[j][at_demand], np.min(cost - mu * dsoc, axis=1)[at_demand])
        np.testing.assert_array_equal(s.feasible[at_demand], finite.any(axis=1)[at_demand])
        np.testing.assert_array_equal(s.max_charge[at_demand],
                                      np.where(finite, dsoc, -np.inf).max(axis=1)[at_demand])


def test_modes_shared_between_keys_are_evaluated_once(monkeypatch, first_args, short_cycle):
    import hevpg_modes.design.screening.modes_cache as mc
    import hevpg_modes.design.screening.run as run_mod

    calls = first_args(mc, "mode_summary", many=False)
    monkeypatch.setattr(run_mod, "_KEY_CHUNK", 1)  # one key per task: modes shared by keys span tasks
    res = screen(make_screen_spec(2, layouts=(0, 57), max_clutches=2), [short_cycle], top=2, presets=False)
    n_mode_uses = sum(len(key_modes(k, component_inertias(), 3)) for k in res.space.distinct_keys())
    assert len(calls) == res.counts["distinct_modes"] < n_mode_uses


def test_presets_ranked_and_saving_columns(short_cycle, tmp_path):
    from hevpg_modes.errors import DPOptionError
    from hevpg_modes.io.outputs.screening import write_screen

    one = screen(make_screen_spec(1, mg2_on_output=True, disconnects=True), [short_cycle], top=3, rank_presets=True)
    (preset,) = one.presets
    assert preset["name"] == "1PG-1" and preset["in_space"] and preset["rank_certified"]
    row = one.rows[preset["rank"] - 1]
    assert row["evaluated"] and row["total_fuel_g"] == pytest.approx(preset["total_fuel_g"], rel=1e-9)
    assert all(r["total_fuel_g"] < preset["total_fuel_g"] * (1 + 1e-9) for r in one.rows[: preset["rank"] - 1])
    best = one.rows[0]
    assert best["saving_vs_presets_pct"] == pytest.approx(
        100 * (preset["total_fuel_g"] - best["total_fuel_g"]) / preset["total_fuel_g"])
    assert best["saving_vs_fewer_pct"] is None
    write_screen(one, tmp_path, plots=False)
    ref = json.loads((tmp_path / "screen.json").read_text())
    assert ref["presets"][0]["name"] == "1PG-1" and "saving_vs_presets_pct" in ref["rows"][0]

    spec2 = make_screen_spec(2, layouts=(0, 57, 120), max_clutches=1)
    two = screen(spec2, [short_cycle], top=3, compare_with=tmp_path / "screen.json")
    assert two.fewer["total_fuel_g"] == pytest.approx(best["total_fuel_g"])
    for r in two.top():
        if r["status"] == "ok":
            assert r["saving_vs_fewer_pct"] == pytest.approx(
                100 * (best["total_fuel_g"] - r["total_fuel_g"]) / best["total_fuel_g"])
    with pytest.raises(DPOptionError, match="needs 0"):
        screen(make_screen_spec(1, mg2_on_output=True), [short_cycle], compare_with=tmp_path / "screen.json")


def test_stored_summaries_are_float32_lower_bounds():
    """The screening keeps the Lagrangian minima in float32 rounded toward -inf: never above the exact value."""
    from hevpg_modes.design.screening.modes_cache import ModeSummary, stored_summary

    rng = np.random.default_rng(3)
    exact = np.concatenate([rng.normal(0.0, 2.0, (3, 500)), np.full((3, 1), np.inf)], axis=1)
    s = ModeSummary(np.ones(501, dtype=bool), exact, np.zeros(501))
    low = stored_summary(s).lagrangian
    assert low.dtype == np.float32
    assert np.all(low.astype(np.float64) <= exact)
    assert np.isinf(low[:, -1]).all()
    assert np.max(np.abs(low[:, :-1] - exact[:, :-1]) / np.maximum(np.abs(exact[:, :-1]), 1e-30)) < 2.5e-7


@pytest.mark.parametrize("preset, layout", [
    # the presets' own gear numbering (docs/thesis_topologies.md); node 3p + (S, R, C), ground 6
    ("2PG-1", Layout(2, output=4, engine=2, mg1=0, mg2=3, links=((1, 5),))),
    ("2PG-2", Layout(2, output=5, engine=1, mg1=0, mg2=3, links=((1, 4),))),
])
def test_two_pg_presets_are_in_their_space_in_every_gear_order(preset, layout):
    # Their canonical layout numbers the gears the other way round, so with the ratios
    # 2.6, 2.63 given per gear position only --ratio-orders all holds them.
    position = unique_layouts(2, "none", 1).index(canonical_layout(layout))
    want = {relation_key(m) for m in modes_for(preset)}
    inertias = component_inertias()
    found = {}
    for orders in ("canonical", "all"):
        space = build_space(make_screen_spec(2, links=1, layouts=(position,), ratio_orders=orders))
        found[orders] = [c for c in space.classes
                         if {relation_key(m) for k in c.keys for m in key_modes(k, inertias, 3)} == want]
    assert found["canonical"] == []
    assert len(found["all"]) == 1
    assert any(m.layout == layout for m in found["all"][0].members)


def test_ratio_orders_screen_finds_the_preset_with_its_fuel(short_cycle):
    short_cycle = DriveCycle("us06-20", short_cycle.time_s[:21], short_cycle.speed_m_s[:21])
    layout = Layout(2, output=4, engine=2, mg1=0, mg2=3, links=((1, 5),))  # 2PG-1
    position = unique_layouts(2, "none", 1).index(canonical_layout(layout))
    spec = make_screen_spec(2, links=1, layouts=(position,), ratio_orders="all")
    res = screen(spec, [short_cycle], top=1)
    (found,) = [p for p in res.presets if p["name"] == "2PG-1"]
    assert found["in_space"] and "note" not in found
    # the class the screening found for it has the preset's own DP fuel
    row = next(r for r in res.rows if r["design"] == found["design"])
    member = res.space.classes[row["_index"]].representative
    r = dp_design(member, spec.enumeration.ratios, [short_cycle], DPOptions())
    assert r["fuel_g_by_cycle"][short_cycle.name] == pytest.approx(found["total_fuel_g"], rel=1e-9)


def test_bad_ratio_orders():
    with pytest.raises(EnumerationError, match="ratio-orders"):
        make_screen_spec(2, ratio_orders="some")


def test_a_preset_outside_the_space_says_why():
    from hevpg_modes.design.screening.references import absence_note
    from hevpg_modes.gears.topology import load_topology

    assert "--ratio-orders all" in absence_note(make_screen_spec(2, links=1), load_topology("2PG-1"))
    assert "not in this space" in absence_note(make_screen_spec(2), load_topology("2PG-1"))  # no links there
    assert "--disconnects" in absence_note(make_screen_spec(1, mg2_on_output=True), load_topology("1PG-1"))
    assert "clutch set" in absence_note(make_screen_spec(2, links=1, max_clutches=2, ratio_orders="all"),
                                        load_topology("2PG-2"))
    # the two-mode's space: 2PG-1's layout and clutches fit, its ratios do not
    note = absence_note(make_screen_spec(2, links=1, max_clutches=4, ratio="10/7,2.69", ratio_orders="all"),
                        load_topology("2PG-1"))
    assert "its gear ratios (13/5,263/100) are not this space's (10/7,269/100): screen with --ratio" in note


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["3PG-1", "3PG-2"])
def test_three_pg_presets_are_in_their_space(preset):
    # `--pgs 3 --links 2 --ratio 2` (3PG-2: `--clutches 4`), restricted to the preset's layout
    from hevpg_modes.gears.topology import load_topology
    from hevpg_modes.layouts.identity import layout_of_topology

    topology = load_topology(preset)
    position = unique_layouts(3, "none", 2).index(canonical_layout(layout_of_topology(topology)))
    space = build_space(make_screen_spec(3, links=2, ratio="2", layouts=(position,),
                                         max_clutches=len(topology.clutches)))
    want = {relation_key(m) for m in modes_for(topology)}
    inertias = component_inertias()
    hits = [c for c in space.classes if {relation_key(m) for k in c.keys for m in key_modes(k, inertias, 3)} == want]
    assert len(hits) == 1


def test_rank_a_topology_file_exactly_in_the_space(short_cycle):
    """screen(rank=[...]): a production gearbox's certified rank, the best design, what it lacks."""
    from hevpg_modes.gears.topology import load_topology

    udds = load_cycle("udds")
    cycle = DriveCycle("udds-60", udds.time_s[:61], udds.speed_m_s[:61])  # gentle: the single-PG THS follows it
    ths = load_topology("THS-NHW20")
    res = screen(make_screen_spec(1, mg2_on_output=True), [cycle], top=2, presets=False, rank=[ths])
    (entry,) = res.ranked
    assert entry["name"] == "THS-NHW20" and entry["in_space"]
    row = next(r for r in res.rows if r["design"] == entry["design"])
    assert row["evaluated"] and row["objective_g"] == pytest.approx(entry["objective_g"], rel=1e-9)
    # certified: every class that could beat it was evaluated, so its rank is its place in the ranking
    assert entry["status"] == "ok" and entry["rank_certified"] and entry["rank"] == row["rank"]
    better = [r for r in res.rows if r["status"] == "ok" and r["objective_g"] is not None
              and r["objective_g"] < entry["objective_g"]]
    assert all(r["evaluated"] for r in better) and len(better) == entry["rank"] - 1
    assert entry["best_design"] == res.rows[0]["design"]
    lacks = entry["best_has"]["mode_types_it_lacks"]
    assert set(lacks) == set(res.rows[0]["mode_types"]) - set(row["mode_types"])
    assert res.to_json()["ranked"][0]["name"] == "THS-NHW20"


def test_a_rank_budget_gives_a_certified_interval_around_the_exact_rank(short_cycle):
    spec = make_screen_spec(1, mg2_on_output=True)
    every = screen(spec, [short_cycle], top=48, presets=False)  # a DP of every class that can follow
    ok = [i for i, r in enumerate(every.rows) if r["status"] == "ok" and r["evaluated"]]
    target = ok[len(ok) // 2]  # a design half way down the ranking
    topology, exact_rank = every.topology(target), every.rows[target]["rank"]
    exact = screen(spec, [short_cycle], top=2, rank=[topology], presets=False)
    (placed,) = exact.ranked
    assert placed["rank_certified"] and placed["rank"] == exact_rank == placed["rank_upper"]
    lean = screen(spec, [short_cycle], top=2, rank=[topology], presets=False, rank_budget=0)
    (interval,) = lean.ranked
    # The budget only withholds the DPs the rank needs: the top stays certified, the rank becomes an interval.
    assert [r["total_fuel_g"] for r in lean.top()] == [r["total_fuel_g"] for r in exact.top()]
    assert lean.counts["dp_runs"] < exact.counts["dp_runs"]
    assert not interval["rank_certified"] and interval["undetermined_classes"] > 0
    assert interval["rank"] <= exact_rank <= interval["rank_upper"]
    assert interval["rank_upper"] - interval["rank"] == interval["undetermined_classes"]


def test_the_large_batches_of_an_exact_rank_dp_the_same_classes(short_cycle, monkeypatch):
    """Past the certificates the floor alone keeps a pair, so batching those pairs 8 to a batch changes nothing."""
    import hevpg_modes.design.screening.branch as branch

    spec = make_screen_spec(1, either_mg_on_output=True)
    every = screen(spec, [short_cycle], top=2, presets=False)
    worst = max((i for i, r in enumerate(every.rows) if r["status"] == "ok" and r["evaluated"]),
                key=lambda i: every.rows[i]["objective_g"])
    runs = {}
    for factor in (1, branch._FLOOR_BATCH):
        monkeypatch.setattr(branch, "_FLOOR_BATCH", factor)
        res = screen(spec, [short_cycle], top=2, presets=False, rank=[every.topology(worst)])
        runs[factor] = ({r["design"]: r["objective_g"] for r in res.rows if r["evaluated"]}, res.ranked[0]["rank"],
                        res.counts["dp_runs"])
    assert branch._FLOOR_BATCH == 8 and runs[1] == runs[8]
    assert runs[8][2] > 2 * 4  # more DPs than two plain batches: the floor's batches were used
