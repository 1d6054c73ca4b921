"""Shift sequencing (hevpg_modes.shifting) and its use by the forward simulation."""

from __future__ import annotations

import pytest
from scenarios import mode_switch_case

from hevpg_modes.components.params import load_powertrain
from hevpg_modes.policy import TimeTablePolicy
from hevpg_modes.shifting import ShiftStep, actuation_deficit, plan_shift
from hevpg_modes.simulate import Gearbox, SimConfig, simulate
from hevpg_modes.topology import load_topology


@pytest.fixture(scope="module")
def gb_2pg1():
    return Gearbox(load_topology("2PG-1"))


def test_actuation_deficit_counts_free_speeds_against_actuators(gb_2pg1):
    # 2PG-1: 'none' is the 3-DoF neutral state; CL2 (engine braked) has two free speeds and two MGs
    none, cl2 = gb_2pg1.state(()), gb_2pg1.state(("CL2",))
    assert none.n_free == 3 and cl2.n_free == 2
    assert actuation_deficit(none, engine_running=False) == 1
    assert actuation_deficit(none, engine_running=True) == 0
    assert actuation_deficit(cl2, engine_running=False) == 0


def test_2pg1_series_request_from_2ev_goes_through_the_ev_state(gb_2pg1):
    """CL1+CL2 -> CL3 with the engine at rest: never synchronise in the under-actuated neutral state."""
    plan = plan_shift(gb_2pg1.state, ("CL1", "CL2"), ("CL3",), engine_running=False)
    assert plan == [ShiftStep("release", ("CL1",)), ShiftStep("engage", ("CL3",)), ShiftStep("release", ("CL2",))]
    # every synchronisation happens in a fully actuated state
    state = {"CL1", "CL2"}
    for step in plan:
        if step.kind == "engage":
            assert actuation_deficit(gb_2pg1.state(tuple(state)), False) == 0
            state |= set(step.clutches)
        else:
            state -= set(step.clutches)
    assert state == {"CL3"}


def test_simplest_order_is_kept_when_it_is_actuated(gb_2pg1):
    # with the engine running, the neutral state is fully actuated: release both, then engage
    plan = plan_shift(gb_2pg1.state, ("CL1", "CL2"), ("CL3",), engine_running=True)
    assert plan == [ShiftStep("release", ("CL1", "CL2")), ShiftStep("engage", ("CL3",))]
    assert plan_shift(gb_2pg1.state, ("CL1",), ("CL1",), False) == []
    assert plan_shift(gb_2pg1.state, ("CL1", "CL3"), ("CL1",), False) == [ShiftStep("release", ("CL3",))]


def test_rejected_intermediate_states_are_not_visited(gb_2pg1):
    # the EV state rejected (e.g. a speed out of range): through the input-split state CL1 instead
    plan = plan_shift(gb_2pg1.state, ("CL1", "CL2"), ("CL3",), False, allowed=lambda st: st.label != "CL2")
    assert plan == [ShiftStep("release", ("CL2",)), ShiftStep("engage", ("CL3",)), ShiftStep("release", ("CL1",))]
    # both rejected: no fully actuated order is left, so the simplest one
    plan = plan_shift(gb_2pg1.state, ("CL1", "CL2"), ("CL3",), False, allowed=lambda st: st.label not in ("CL1", "CL2"))
    assert plan == [ShiftStep("release", ("CL1", "CL2")), ShiftStep("engage", ("CL3",))]


def test_forward_shift_2ev_to_series_completes_only_with_planning():
    """2PG-1 cruising in 2EV at 60 km/h, then the series mode: with shift planning the CL3
    synchronisation completes (in CL2) and the car keeps following; releasing both clutches first
    leaves the neutral state, where it does not (measured: aborted, speed lost)."""
    topo = load_topology("2PG-1")
    pt = load_powertrain()
    cycle, frame = mode_switch_case("2ev-then-series", 60.0, 10.0, 30.0, "CL1+CL2", "CL3", 15.0, 250.0, 60.0)
    runs = {plan: simulate(topo, cycle, TimeTablePolicy(frame, topo), pt, SimConfig(dt_s=0.02, shift_planning=plan))
            for plan in (True, False)}
    planned, simple = runs[True], runs[False]
    assert planned.summary["aborted_synchronisations"] == 0
    assert planned.frame["clutch_state"].iloc[-1] == "CL3"
    assert planned.summary["speed_rms_kmh"] < 1.0
    assert (planned.events["vehicle_speed_jump_kmh"] < 0.05).all()
    # the simple order is measurably worse on the same request
    assert simple.summary["aborted_synchronisations"] >= 1
    assert simple.summary["speed_rms_kmh"] > 3 * planned.summary["speed_rms_kmh"]
