"""The screening's transition bound (hevpg_modes.design.screening.bound.transition_bounds) with physical costs.

The bound is a DP over a class's modes with the per-step Lagrangian minima as stage costs and a lower bound
of each change's physical cost as edge costs (docs/screening.md, "The transition bound").  Checked here: the
edge cost against the DP's own TransitionCostModel.cost_g, a hand-made two-mode case, the smallest speeds the
summaries keep against the DP's candidates, and on every class of the 1-PG space (MG2 on the output, the
first 120 s of US06): the bound is at most the DP total and at least the plain bound, and the branch and
bound's top k equal those of a DP of every class (and, bound below DP, on three 2-PG layouts).  Also the
per-group certificate (``top_per_group``): the best design of each clutch count equals that of a DP of
every class, and the rows say which certificate they carry.
"""

import numpy as np
import pytest

from hevpg_modes.cycles.drive_cycle import DriveCycle, load_cycle
from hevpg_modes.design.objective import OBJECTIVE_COLUMN as OBJECTIVE
from hevpg_modes.design.objective import Objective
from hevpg_modes.design.screening.bound import change_cost_lower_g, mode_table, transition_bounds
from hevpg_modes.design.screening.branch import branch_and_bound, prepare_variant
from hevpg_modes.design.screening.modes_cache import ModeSummary, mode_summary
from hevpg_modes.design.screening.runner import Runner
from hevpg_modes.design.screening.space import make_screen_spec
from hevpg_modes.design.screening.tasks import dp_design
from hevpg_modes.energy.candidates import generate_candidates, resolve_grid, step_demand
from hevpg_modes.energy.dp.options import DPOptions
from hevpg_modes.energy.operating_modes import operating_modes
from hevpg_modes.energy.transition_costs import TransitionCostModel
from hevpg_modes.gears.topology import load_topology

FUEL = Objective()
PHYSICAL = DPOptions(transition_costs="physical")
TOP = 3


@pytest.fixture(scope="module")
def cycle():
    us06 = load_cycle("us06")
    return DriveCycle("us06-120", us06.time_s[:121], us06.speed_m_s[:121])


@pytest.fixture(scope="module")
def model(powertrain):
    return TransitionCostModel.of(powertrain)


@pytest.fixture(scope="module")
def space(cycle, powertrain):
    """The 1-PG variant, its every followable class DP-ed, and the raw transition bound of each."""
    spec = make_screen_spec(1, mg2_on_output=True)
    var = prepare_variant(spec, [cycle], FUEL, PHYSICAL, powertrain, Runner(None, False), None, 1)
    plain = var.bounds.lower_bound[var.order, 0].copy()
    tight = transition_bounds(var.table, [var.class_modes[i] for i in var.order], var.output_speeds,
                              var.transition_model)[:, 0]
    dp = [dp_design(var.space.classes[i].representative, spec.enumeration.ratios, [cycle], PHYSICAL, powertrain)
          for i in var.order]
    return spec, var, plain, tight, dp


def test_the_edge_cost_is_the_dps_cost_at_the_candidates_speeds_and_below_it_above_them(model):
    rng = np.random.default_rng(7)
    n = 400
    old_on, new_on = rng.random(n) < 0.5, rng.random(n) < 0.5
    before = rng.uniform(-300.0, 500.0, (n, 3))
    before[rng.random((n, 3)) < 0.2] = np.nan  # free speeds of the old mode
    after = rng.uniform(-300.0, 500.0, (n, 3))
    after[:, 0] = np.abs(after[:, 0])  # an engine-on candidate turns forwards
    after[rng.random((n, 3)) < 0.1] = np.nan  # unknown speeds (idle machines)
    exact = model.cost_g(old_on, new_on, tuple(before.T), tuple(after.T))
    ordered = np.nan_to_num(after, nan=0.0)
    ordered = np.stack([np.maximum(ordered[:, 0], 0.0), np.abs(ordered[:, 1]), np.abs(ordered[:, 2])], axis=1)
    np.testing.assert_allclose(change_cost_lower_g(model, old_on, new_on, before, ordered), exact, rtol=1e-12,
                               atol=1e-15)
    lower = change_cost_lower_g(model, old_on, new_on, before, ordered * rng.uniform(0.0, 1.0, (n, 3)))
    assert np.all(lower <= exact + 1e-15) and np.all(lower >= 0.0)
    starts = new_on & ~old_on
    assert np.all(lower[starts] >= model.start_fuel_g)  # the start fuel is always paid


def _summary(lagrangian, min_speed, ratio):
    lag = np.array([lagrangian], dtype=float)
    n = lag.shape[1]
    return ModeSummary(np.ones(n, dtype=bool), lag, np.zeros(n), np.array(min_speed, dtype=float), np.array(ratio))


def test_a_start_forced_by_the_stage_costs_is_paid_once(model):
    # Mode "ev" (engine off, engine at rest) is cheapest at steps 0 and 2, "hybrid" (engine on) at step 1.
    ev = _summary([1.0, 9.0, 1.0], [[0.0] * 3, [50.0] * 3, [60.0] * 3], [np.nan, 2.0, 3.0])
    on = _summary([5.0, 2.0, 5.0], [[100.0] * 3, [40.0] * 3, [60.0] * 3], [np.nan, 1.0, 3.0])
    table, key_modes = mode_table({"k": [("ev", False, 1, [ev]), ("on", True, 3, [on])]})
    w_out = np.array([10.0, 10.0, 10.0])
    start = float(model.cost_g(False, True, (np.nan, 20.0, 30.0), (100.0, 40.0, 60.0)))  # ev at step 1 -> on
    stop = float(model.cost_g(True, False, (np.nan, 10.0, 30.0), (0.0, 50.0, 60.0)))  # on at step 2 -> ev
    assert start > model.start_fuel_g and stop > 0.0
    # Switching twice (1 + 2 + 1 + both changes) against staying in one mode (7 in "on", 11 in "ev").
    expected = min(4.0 + start + stop, 1.0 + 2.0 + 5.0 + start, 5.0 + 2.0 + 1.0 + stop, 12.0, 11.0)
    got = transition_bounds(table, [key_modes["k"]], [w_out], model)
    assert got[0, 0] == pytest.approx(expected, rel=1e-12)
    assert got[0, 0] > 4.0  # the plain bound: 1 + 2 + 1
    # Summaries saved before the speeds were kept: speeds 0, references free -- only the start fuel remains.
    old = [ModeSummary(s.feasible, s.lagrangian, s.max_charge) for s in (ev, on)]
    table0, _ = mode_table({"k": [("ev", False, 1, [old[0]]), ("on", True, 3, [old[1]])]})
    assert transition_bounds(table0, [key_modes["k"]], [w_out], model)[0, 0] == pytest.approx(
        4.0 + model.start_fuel_g)


def test_the_smallest_speeds_are_at_most_those_of_the_dps_candidates(cycle, powertrain):
    grid = resolve_grid("default")
    demand = step_demand(cycle, powertrain)
    modes = operating_modes(load_topology("1PG-1"))
    cands = generate_candidates(modes, powertrain, demand, grid)
    at_demand = cands.info.delivered_target_nm == demand.output_torque_demand_nm
    for mode, mc in zip(modes, cands.modes):
        s = mode_summary(mode, powertrain, demand, grid, powertrain.battery.capacity_j, [1.0], chunk_points=20_000)
        finite = np.isfinite(mc.data["fuel_rate_g_s"])
        rows = at_demand & finite.any(axis=1)
        for r, (name, order) in enumerate((("engine_speed_rad_s", lambda w: np.maximum(w, 0.0)),
                                           ("mg1_speed_rad_s", np.abs), ("mg2_speed_rad_s", np.abs))):
            w = order(np.nan_to_num(np.broadcast_to(mc.data[name], finite.shape), nan=0.0))
            smallest = np.where(finite, w, np.inf).min(axis=1)
            assert np.all(s.min_speed[r][rows] <= smallest[rows] + 1e-12), (mode.mode_name, name)
            # The DP keeps a Pareto subset of the grid: its smallest speed is mostly the grid's.
            assert np.mean(s.min_speed[r][rows] == smallest[rows]) > 0.5, (mode.mode_name, name)


def test_the_transition_bound_is_between_the_plain_bound_and_the_dp_total_for_every_class(space):
    _, var, plain, tight, dp = space
    assert len(var.order) == 16
    rises = []
    for lb, tb, r in zip(plain, tight, dp):
        assert r["status"] == "ok"
        total = r["fuel_g_by_cycle"]["us06-120"]
        assert tb <= total * (1 + 1e-9) + 1e-9
        assert tb >= lb - 1e-6 * abs(lb)
        rises.append((tb - lb) / (total - lb))
    # The transition costs are 1-3 % of these totals; the bound closes most of the gap they open.
    assert np.median(rises) > 0.5


def test_on_three_2pg_layouts_the_bound_is_below_every_class_dp(cycle, powertrain):
    short = DriveCycle("us06-60", cycle.time_s[:61], cycle.speed_m_s[:61])
    spec = make_screen_spec(2, layouts=(0, 57, 120), max_clutches=2)
    var = prepare_variant(spec, [short], FUEL, PHYSICAL, powertrain, Runner(None, False), None, 1)
    assert len(var.order) > 10
    tight = transition_bounds(var.table, [var.class_modes[i] for i in var.order], var.output_speeds,
                              var.transition_model)[:, 0]
    for i, tb in zip(var.order, tight):
        r = dp_design(var.space.classes[i].representative, spec.enumeration.ratios, [short], PHYSICAL, powertrain)
        if r["status"] == "ok":
            assert var.bounds.lower_bound[i, 0] - 1e-9 <= tb <= r["fuel_g_by_cycle"][short.name] * (1 + 1e-9) + 1e-9


def test_the_top_k_of_the_branch_and_bound_are_those_of_a_dp_of_every_class(space, cycle, powertrain):
    spec, var, _, _, dp = space
    totals = sorted((r["fuel_g_by_cycle"][cycle.name], i) for i, r in zip(var.order, dp))
    fresh = prepare_variant(spec, [cycle], FUEL, PHYSICAL, powertrain, Runner(None, False), None, 1)
    results, _ = branch_and_bound([fresh], TOP, Runner(None, False), 2, FUEL, [cycle.name])
    found = sorted((r["weighted_g"], i) for i, r in results[0].items() if r["status"] == "ok")[:TOP]
    assert [i for _, i in found] == [i for _, i in totals[:TOP]]
    np.testing.assert_allclose([g for g, _ in found], [g for g, _ in totals[:TOP]], rtol=1e-12)
    # Every pair left out has a bound above the k-th best; every pair DP-ed had its bound tightened first.
    kth = found[-1][0]
    skipped = [i for i in fresh.order if i not in results[0]]
    assert skipped and all(fresh.weighted_lb[i] > kth for i in skipped)
    assert fresh.tightened[list(results[0])].all()


def test_the_tight_bounds_spare_dps_the_plain_bounds_need(space, cycle, powertrain):
    spec, _, _, _, dp = space
    best = min(r["fuel_g_by_cycle"][cycle.name] for r in dp)
    runs = {}
    for tighten in (False, True):
        var = prepare_variant(spec, [cycle], FUEL, PHYSICAL, powertrain, Runner(None, False), None, 1)
        if not tighten:
            var.transition_model = None  # the plain bounds only, as before the transition bound
        results, _ = branch_and_bound([var], 1, Runner(None, False), 2, FUEL, [cycle.name])
        assert min(r["weighted_g"] for r in results[0].values()) == pytest.approx(best, rel=1e-12)
        runs[tighten] = len(results[0])
    assert runs[True] < runs[False]


def test_the_best_of_each_clutch_count_is_certified_with_top_per_group(space, cycle, powertrain):
    spec, var, _, _, dp = space
    n_clutches = {i: len(var.space.classes[i].representative.clutches) for i in var.order}
    exhaustive: dict[int, float] = {}
    for i, r in zip(var.order, dp):
        g = n_clutches[i]
        exhaustive[g] = min(exhaustive.get(g, np.inf), r["fuel_g_by_cycle"][cycle.name])
    assert len(exhaustive) > 1
    fresh = prepare_variant(spec, [cycle], FUEL, PHYSICAL, powertrain, Runner(None, False), None, 1)
    results, _ = branch_and_bound([fresh], 1, Runner(None, False), 2, FUEL, [cycle.name], top_per_group=1)
    found: dict[int, float] = {}
    for i, r in results[0].items():
        found[n_clutches[i]] = min(found.get(n_clutches[i], np.inf), r["weighted_g"])
    assert found == pytest.approx(exhaustive, rel=1e-12)
    # A class left out is above both its group's best and the overall best.
    for i in set(fresh.order) - set(results[0]):
        assert fresh.weighted_lb[i] > max(found[n_clutches[i]], min(found.values()))


def test_the_rows_say_which_certificate_they_carry(cycle):
    from hevpg_modes.design.screening.run import screen

    res = screen(make_screen_spec(1, mg2_on_output=True), [cycle], top=1, top_per_group=1, presets=False)
    certified = {r["n_clutches"]: r for r in res.rows if r["certificate"] is not None}
    ok_counts = {r["n_clutches"] for r in res.rows if r["status"] == "ok"}
    assert set(certified) == ok_counts
    assert [r["certificate"] for r in res.rows[:1]] == ["top"]
    for g, r in certified.items():
        group = [x for x in res.rows if x["status"] == "ok" and x["n_clutches"] == g]
        assert r is group[0] and r["clutch_rank"] == 1 and r["evaluated"]
        assert all(x[OBJECTIVE] >= r[OBJECTIVE] for x in group if x["evaluated"])
        assert all(x["lower_bound_g"] > r[OBJECTIVE] for x in group if not x["evaluated"])
    out = res.to_json()
    assert [b["n_clutches"] for b in out["best_per_clutches"]] == sorted(ok_counts)
    assert out["rows"][0]["certificate"] == "top"
    off = screen(make_screen_spec(1, mg2_on_output=True), [cycle], top=1, top_per_group=0, presets=False)
    assert off.counts["dp_runs"] < res.counts["dp_runs"] and "best_per_clutches" not in off.to_json()
    assert [r["certificate"] for r in off.rows if r["certificate"]] == ["top"]


def test_stored_smallest_speeds_are_float16_rounded_down():
    from hevpg_modes.design.screening.modes_cache import stored_summary

    rng = np.random.default_rng(5)
    exact = rng.uniform(0.0, 900.0, (3, 500))
    s = ModeSummary(np.ones(500, dtype=bool), np.zeros((1, 500)), np.zeros(500), exact, np.array([np.nan, 1.0, 0.0]))
    low = stored_summary(s).min_speed
    assert low.dtype == np.float16
    assert np.all(low.astype(np.float64) <= exact) and np.all(low >= 0)
    assert np.max((exact - low) / np.maximum(exact, 1.0)) < 1e-3  # float16: within 0.1 %
    np.testing.assert_array_equal(stored_summary(s).reference_ratio, s.reference_ratio)


def test_a_chord_of_the_stored_minima_is_below_the_minimum_between(cycle, powertrain):
    """Between grid multipliers the bound uses chords: each per-step minimum is concave in μ."""
    from hevpg_modes.design.screening.bound import _stage_costs

    grid = resolve_grid("default")
    demand = step_demand(cycle, powertrain)
    mus = np.array([300.0, 330.0, 360.0]) * 10.0
    fine = np.linspace(mus[0], mus[-1], 9)
    for mode in operating_modes(load_topology("1PG-1")):
        exact = mode_summary(mode, powertrain, demand, grid, powertrain.battery.capacity_j, fine).lagrangian
        lag = exact[::4][:, None, :]  # the grid: fine[0], fine[4], fine[8]; one mode
        stage = _stage_costs(lag, np.zeros((1, 1), dtype=np.int64))  # (n, 1, J = 9, 1): the 9 fine multipliers
        assert stage.shape == (exact.shape[1], 1, 9, 1)
        chord = stage[:, 0, :, 0].T  # (9, n)
        ok = np.isfinite(exact)
        np.testing.assert_array_equal(np.isfinite(chord), ok)
        assert np.all(chord[ok] <= exact[ok] + 1e-9 * np.abs(exact[ok]))
        np.testing.assert_array_equal(chord[::4][ok[::4]], exact[::4][ok[::4]])
