"""The certified branch and bound (hevpg_modes.design.screening.branch) and the ranked rows it yields
(hevpg_modes.design.screening.result), on the 48 designs of one PG with MG2 on the output."""

import json
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from hevpg_modes.cycles.drive_cycle import DriveCycle, load_cycle
from hevpg_modes.design.objective import Objective
from hevpg_modes.design.screening.branch import KEY_CHUNK, Variant, branch_and_bound, prepare_variant, scored
from hevpg_modes.design.screening.result import STATUS_ORDER, ResultStore, build_rows, transition_tag
from hevpg_modes.design.screening.runner import Runner
from hevpg_modes.design.screening.space import make_screen_spec
from hevpg_modes.energy.dp.options import DPOptions

#: The fuel-only objective and the DP options of these tests (transition costs off: the bound's own terms).
FUEL = Objective()
OPTIONS = DPOptions(transition_costs="off")

TOP = 3


@pytest.fixture(scope="module")
def cycle():
    us06 = load_cycle("us06")
    return DriveCycle("us06-30", us06.time_s[:31], us06.speed_m_s[:31])


@pytest.fixture(scope="module")
def variant(cycle, powertrain):
    return prepare_variant(make_screen_spec(1, mg2_on_output=True), [cycle], FUEL, OPTIONS, powertrain,
                           Runner(None, False), None, 1)


@pytest.fixture(scope="module")
def searched(variant, cycle):
    results, rejected = branch_and_bound([variant], TOP, Runner(None, False), 2, FUEL, [cycle.name])
    return results[0], rejected[0]


def test_classes_are_ordered_by_bound_among_those_that_can_follow(variant):
    assert isinstance(variant, Variant)
    lb = variant.weighted_lb[variant.order]
    assert np.all(np.diff(lb) >= 0)
    ok = variant.bounds.followable & ~variant.bounds.soc_infeasible
    assert set(variant.order) == set(np.flatnonzero(ok))


def test_every_dp_total_is_above_its_bound(variant, searched):
    results, _ = searched
    assert results
    for i, r in results.items():
        if r["status"] == "ok":
            assert r["weighted_g"] >= variant.weighted_lb[i] * (1 - 1e-9) - 1e-9, i


def test_a_class_left_out_cannot_be_in_the_top_k(variant, searched):
    results, _ = searched
    totals = sorted(r["weighted_g"] for r in results.values() if r["status"] == "ok")
    assert len(totals) >= TOP
    kth = totals[TOP - 1]
    skipped = [i for i in variant.order if i not in results]
    assert skipped, "the bound should spare some DPs"
    assert all(variant.weighted_lb[i] > kth for i in skipped)


def test_a_refused_class_is_not_evaluated(variant, cycle):
    first = variant.order[0]
    results, rejected = branch_and_bound([variant], TOP, Runner(None, False), 2, FUEL, [cycle.name],
                                         admit=lambda v, i: {"failed": "launch"} if i == first else None)
    assert first not in results[0] and rejected[0] == {first: {"failed": "launch"}}


def test_the_rows_rank_ok_designs_by_fuel_first(variant, searched, cycle):
    results, _ = searched
    rows = build_rows(variant.space, variant.bounds, variant.weighted_lb, results, [cycle.name],
                      variant.table, variant.class_modes, [cycle.dt_s])
    assert [r["rank"] for r in rows] == list(range(1, len(rows) + 1))
    assert len(rows) == len(variant.space.classes)
    order = [STATUS_ORDER[r["status"]] for r in rows]
    assert order == sorted(order)
    evaluated_ok = [r["total_fuel_g"] for r in rows if r["status"] == "ok" and r["evaluated"]]
    assert evaluated_ok == sorted(evaluated_ok) and rows[0]["evaluated"]
    for r in rows:
        if r["evaluated"] and r["status"] == "ok":
            assert r["lower_bound_g"] <= r["total_fuel_g"] * (1 + 1e-9)


def test_scored_adds_the_weighted_fuel_and_the_objective():
    r = {"fuel_g_by_cycle": {"a": 10.0, "b": 4.0}}
    out = scored(r, Objective(weights=(0.5, 2.0), clutch_cost_g=1.5), ["a", "b"], n_clutches=2)
    assert out["weighted_g"] == pytest.approx(13.0) and out["objective_g"] == pytest.approx(16.0)
    assert "weighted_g" not in r  # a copy
    missing = scored({"fuel_g_by_cycle": {"a": 10.0, "b": None}}, FUEL, ["a", "b"], 0)
    assert missing["weighted_g"] is None and missing["objective_g"] is None


def test_the_key_chunk_is_positive():
    assert KEY_CHUNK > 0


def test_the_result_store_keeps_modes_and_results_and_skips_a_torn_line(tmp_path, cycle):
    spec = make_screen_spec(1, mg2_on_output=True)
    store = ResultStore(tmp_path, spec, [cycle], [1.0], "sustain", 0.0, "default")
    assert store.load_modes() is None and store.load_results() == {}
    store.save_modes({"k": [("rk", True, 3, [np.arange(3.0)])]})
    assert store.load_modes()["k"][0][:3] == ("rk", True, 3)
    store.append_result("c1", {"status": "ok", "fuel": 1.5})
    store.append_result("c2", {"status": "ok", "fuel": 2.5})
    with open(store.results_path, "a") as fh:
        fh.write('{"class_id": "c3", "res')  # an interrupted write
    assert store.load_results() == {"c1": {"status": "ok", "fuel": 1.5}, "c2": {"status": "ok", "fuel": 2.5}}
    assert all(json.loads(line) for line in store.results_path.read_text().splitlines()[:2])
    # options that change results get their own folder; the same options find the same one
    assert ResultStore(tmp_path, spec, [cycle], [1.0], "sustain", 0.0, "default").dir == store.dir
    assert ResultStore(tmp_path, spec, [cycle], [1.0], "free", 0.0, "default").dir != store.dir
    assert ResultStore(tmp_path, spec, [cycle], [1.0], "sustain", 0.0, "default", tag="x").dir != store.dir


def test_transition_tag_keeps_older_folders_valid():
    assert transition_tag("off") == ""
    assert transition_tag("physical") == "transition_costs=physical"


class _RecordingRunner(Runner):
    """A runner on threads that keeps each submitted batch and, at that moment, the results collected so far."""

    def __init__(self, executor):
        super().__init__(executor, False)
        self.batches, self.collected = [], []

    def submit(self, fn, tasks, desc):
        in_flight = sum(len(names) for names, _ in self.batches) - len(self.collected)
        self.batches.append(([t[0].name for t in tasks], list(self.collected)))
        self.most_in_flight = max(getattr(self, "most_in_flight", 0), in_flight + len(tasks))
        return super().submit(fn, tasks, desc)

    def collect(self, pending):
        out = super().collect(pending)
        self.collected += [r["fuel_g_by_cycle"] for r in out]
        return out


def test_no_dp_is_submitted_that_the_results_before_it_prune(cycle, powertrain):
    """Each DP is chosen by the results collected before it, while the workers run the DPs in flight."""
    def fresh():  # no DP results kept from other tests
        return prepare_variant(make_screen_spec(1, mg2_on_output=True), [cycle], FUEL, OPTIONS, powertrain,
                               Runner(None, False), None, 1)

    variant = fresh()
    name_of = {c.representative.name: i for i, c in enumerate(variant.space.classes)}
    with ThreadPoolExecutor(2) as pool:
        runner = _RecordingRunner(pool)
        results, _ = branch_and_bound([variant], TOP, runner, 2, FUEL, [cycle.name])
    assert sum(len(names) for names, _ in runner.batches) == len(results[0]) > TOP
    for k, (names, before) in enumerate(runner.batches):
        totals = sorted(sum(f.values()) for f in before if all(v is not None for v in f.values()))
        kth = totals[TOP - 1] if len(totals) >= TOP else np.inf
        for name in names:
            assert variant.weighted_lb[name_of[name]] <= kth * (1 + 1e-9) + 1e-9, (k, name)
    # n_batch 2: one DP more in flight than one worker would need, never more
    assert runner.most_in_flight == 2
    serial, _ = branch_and_bound([fresh()], TOP, Runner(None, False), 2, FUEL, [cycle.name])
    assert sorted(serial[0]) == sorted(results[0])
