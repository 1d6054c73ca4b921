"""Sizing search, its ranked result and the local refinement (hevpg_modes.design.sizing.search, .result, .refine),
on one PG with MG2 on the output over the first 20 s of US06."""

import numpy as np
import pytest

from hevpg_modes.cycles.drive_cycle import DriveCycle, load_cycle
from hevpg_modes.design.objective import Objective
from hevpg_modes.design.screening.branch import prepare_variant
from hevpg_modes.design.screening.runner import Runner
from hevpg_modes.design.screening.space import make_screen_spec
from hevpg_modes.design.sizing.refine import RefinedSizing, refine_sizing
from hevpg_modes.design.sizing.result import PARETO_OBJECTIVES, SizingResult
from hevpg_modes.design.sizing.search import RequirementGate, size_screen
from hevpg_modes.design.sizing.variables import variant_grid
from hevpg_modes.energy.dp.options import DPOptions


@pytest.fixture(scope="module")
def cycle():
    us06 = load_cycle("us06")
    return DriveCycle("us06-20", us06.time_s[:21], us06.speed_m_s[:21])


@pytest.fixture(scope="module")
def spec():
    return make_screen_spec(1, mg2_on_output=True)


@pytest.fixture(scope="module")
def sized(spec, cycle):
    return size_screen(spec, [cycle], variant_grid(1, mg2_scales="1,1.25"), top=3)


def test_every_pair_of_variant_and_class_is_one_ranked_row(sized, spec):
    assert isinstance(sized, SizingResult)
    assert {r["mg2_scale"] for r in sized.rows} == {1.0, 1.25}
    assert len(sized.rows) == 2 * 48  # two MG2 sizes x the 48 design classes
    assert [r["rank"] for r in sized.rows] == list(range(1, len(sized.rows) + 1))
    assert sized.top() == sized.rows[:3] and sized.top(5) == sized.rows[:5]


def test_the_top_is_certified_across_variants(sized):
    ok = [r for r in sized.rows if r["status"] == "ok" and r["evaluated"]]
    totals = [r["total_fuel_g"] for r in ok]
    assert totals == sorted(totals)
    for r in ok:  # a DP total is never below its bound
        assert r["total_fuel_g"] >= r["lower_bound_g"] * (1 - 1e-9)
    kth = totals[2]
    unevaluated = [r for r in sized.rows if r["status"] == "ok" and not r["evaluated"]]
    assert unevaluated and all(r["lower_bound_g"] > kth for r in unevaluated)
    # a bigger MG2 is heavier and dearer
    by_scale = {r["mg2_scale"]: r for r in sized.rows}
    assert by_scale[1.25]["vehicle_mass_kg"] > by_scale[1.0]["vehicle_mass_kg"]
    assert by_scale[1.25]["cost_usd"] > by_scale[1.0]["cost_usd"]


def test_the_pareto_fronts_are_not_dominated(sized):
    front = sized.pareto()
    assert set(front["objective"]) <= set(PARETO_OBJECTIVES) and len(front)
    ok = [r for r in sized.rows if r["status"] == "ok" and r["evaluated"]]
    for obj, part in front.groupby("objective"):
        # along the front a larger cost buys strictly less fuel
        part = part.sort_values("x")
        assert np.all(np.diff(part["total_fuel_g"]) < 0)
        for _, p in part.iterrows():  # no design is at most as dear and uses less fuel
            assert not any(r[obj] <= p["x"] and r["total_fuel_g"] < p["total_fuel_g"] for r in ok), (obj, p["design"])


def test_the_requirement_gate_reads_followability_from_the_bounds(spec, cycle, powertrain):
    variant = prepare_variant(spec, [cycle], Objective(), DPOptions(), powertrain, Runner(None, False), None, 1)
    gate = RequirementGate(f"follow={cycle.name}", [variant], [cycle.name],
                           lambda v, i: variant.space.classes[i].representative.to_topology())
    for i in range(len(variant.space.classes)):
        (check,) = gate.check(0, i)
        assert check["passed"] == bool(variant.bounds.unmet_steps[i, 0] == 0)
        assert (gate(0, i) is None) == check["passed"]
    # an impossible figure fails, naming its value
    strict = RequirementGate("accel_0_100_s<=1", [variant], [cycle.name],
                             lambda v, i: variant.space.classes[i].representative.to_topology())
    (failed,) = strict(0, variant.order[0])
    assert failed["figure"] == "accel" and failed["requirement"] == "accel_0_100_s<=1" and failed["value"] > 1 and not failed["passed"]


def test_refinement_never_loses_the_coarse_best(spec, cycle):
    refined = refine_sizing(spec, [cycle], ratio_grid="2.2,3.0", final_drives="3.95", mg2_scales="1", rounds=1, top=2)
    assert isinstance(refined, RefinedSizing) and len(refined.rounds) == 2
    coarse_best = next(r for r in refined.rounds[0].rows if r["status"] == "ok")
    assert refined.best["total_fuel_g"] <= coarse_best["total_fuel_g"]
    # the round searched the best layout only, at ratios within half the coarse spacing of the best
    local = {tuple(r["ratios"]) for r in refined.rounds[1].rows}
    best_ratio = float(coarse_best["ratios"][0])
    assert all(abs(float(rs[0]) - best_ratio) <= 0.4 + 1e-9 for rs in local)
