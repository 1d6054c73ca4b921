"""The screening's lower bounds (hevpg_modes.design.screening.bound) on hand-made per-mode summaries.

For a design with modes m, the bound on a cycle is max over μ of Σ_k min_m L[μ, m, k] (docs/dp.md §6):
each term is checked by hand here, as are followability and the SoC-feasibility line.
"""

import numpy as np
import pytest

from hevpg_modes.design.screening.bound import ClassBounds, ModeTable, class_bounds, mode_table
from hevpg_modes.design.screening.modes_cache import ModeSummary

INF = np.inf


def _summary(lagrangian, feasible=None, max_charge=None):
    lag = np.array(lagrangian, dtype=float)
    n = lag.shape[1]
    return ModeSummary(np.ones(n, dtype=bool) if feasible is None else np.array(feasible),
                       lag, np.zeros(n) if max_charge is None else np.array(max_charge, dtype=float))


@pytest.fixture(scope="module")
def table():
    # two multipliers μ, three steps; mode "b" is shared by both keys
    a = _summary([[1.0, 2.0, 3.0], [0.0, 2.5, 4.0]], max_charge=[0.01, 0.01, 0.01])
    # an infeasible step has an infinite Lagrangian (modes_cache.mode_summary)
    b = _summary([[2.0, 1.0, INF], [3.0, 0.5, INF]], feasible=[True, True, False], max_charge=[-0.01, -0.01, -INF])
    c = _summary([[INF, 9.0, 9.0], [INF, 9.0, 9.0]], feasible=[False, True, True], max_charge=[-0.02, -0.02, -0.02])
    per_key = {"k1": [("a", True, 3, [a]), ("b", False, 4, [b])], "k2": [("b", False, 4, [b]), ("c", False, 1, [c])]}
    return mode_table(per_key)


def test_modes_shared_by_keys_are_stacked_once(table):
    tab, key_modes = table
    assert isinstance(tab, ModeTable) and tab.n_modes == 3
    assert tab.relation_keys == ["a", "b", "c"] and tab.mode_types == [3, 4, 1]
    assert key_modes == {"k1": (0, 1), "k2": (1, 2)}
    # one padding mode at the end that never helps: infeasible, infinite cost, no charge
    assert tab.lagrangian[0].shape == (2, 4, 3)
    assert not tab.feasible[0][3].any() and np.isinf(tab.lagrangian[0][:, 3]).all()


def test_the_bound_is_the_best_multiplier_of_the_per_step_minima(table, powertrain):
    tab, key_modes = table
    bounds = class_bounds(tab, [key_modes["k1"], (0,), (1, 2)], powertrain.battery, 0.8, "free")
    assert isinstance(bounds, ClassBounds)
    # class {a, b}: μ1 min(1,2)+min(2,1)+min(3,inf) = 5; μ2 min(0,3)+min(2.5,0.5)+min(4,inf) = 4.5 -> 5
    assert bounds.lower_bound[0, 0] == pytest.approx(5.0)
    # class {a}: μ1 6, μ2 6.5 -> 6.5 (a single design is bounded by its own modes only)
    assert bounds.lower_bound[1, 0] == pytest.approx(6.5)
    # class {b, c}: μ1 2+1+9 = 12 (c alone at step 3, b alone at step 1); μ2 3+0.5+9 = 12.5 -> 12.5
    assert bounds.lower_bound[2, 0] == pytest.approx(12.5)
    # more modes never raise the bound
    assert bounds.lower_bound[0, 0] <= bounds.lower_bound[1, 0]


def test_a_class_that_cannot_meet_a_step_is_not_followable(table, powertrain):
    tab, _ = table
    bounds = class_bounds(tab, [(1,), (2,), (1, 2)], powertrain.battery, 0.8, "free")
    np.testing.assert_array_equal(bounds.followable, [False, False, True])
    np.testing.assert_array_equal(bounds.unmet_steps[:, 0], [1, 1, 0])
    assert np.isinf(bounds.lower_bound[:2, 0]).all() and np.isfinite(bounds.lower_bound[2, 0])


def test_a_design_that_can_never_charge_cannot_sustain(table, powertrain):
    tab, _ = table
    classes = [(0, 1), (1, 2)]  # with mode a the SoC can rise; b and c only discharge
    sustain = class_bounds(tab, classes, powertrain.battery, 0.8, "sustain")
    np.testing.assert_array_equal(sustain.soc_infeasible, [False, True])
    free = class_bounds(tab, classes, powertrain.battery, 0.8, "free")
    np.testing.assert_array_equal(free.soc_infeasible, [False, False])  # a free final SoC has no end bound


def test_the_bounds_over_the_keys_rows_are_the_bounds_over_the_modes(table, powertrain):
    """A class is a union of keys: any, min and max over the keys' rows are those over its modes."""
    from hevpg_modes.design.screening.bound import grouped_table

    tab, key_modes = table
    keys = list(key_modes)  # k1 = (a, b), k2 = (b, c)
    grouped = grouped_table(tab, [key_modes[k] for k in keys])
    assert grouped.n_modes == 2 and grouped.lagrangian[0].shape == (2, 3, 3)  # two rows and the padding row
    for soc_final in ("free", "sustain"):
        by_keys = class_bounds(grouped, [(0,), (1,), (0, 1)], powertrain.battery, 0.8, soc_final)
        by_modes = class_bounds(tab, [(0, 1), (1, 2), (0, 1, 2)], powertrain.battery, 0.8, soc_final)
        for field in ("followable", "unmet_steps", "lower_bound", "soc_infeasible"):
            np.testing.assert_array_equal(getattr(by_keys, field), getattr(by_modes, field))
