"""The screened design space (hevpg_modes.design.screening.space): designs counted, grouped, named and filtered."""

from math import comb

import pytest

from hevpg_modes.design.screening.space import (
    RATIO_ORDERS,
    DesignClass,
    DesignRecord,
    DesignSpace,
    ScreenSpec,
    build_space,
    disconnect_candidates,
    disconnect_shafts,
    element_name,
    make_screen_spec,
    space_layouts,
)
from hevpg_modes.errors import EnumerationError
from hevpg_modes.gears.classify import classify_topology
from hevpg_modes.layouts.identity import gear_orders
from hevpg_modes.layouts.layout import clutch_candidates, unique_layouts


@pytest.fixture(scope="module")
def space():
    return build_space(make_screen_spec(1, mg2_on_output=True))


def test_every_clutch_set_of_every_layout_is_one_design_in_one_class(space):
    assert isinstance(space, DesignSpace) and isinstance(space.spec, ScreenSpec)
    layouts = unique_layouts(1, "mg2")
    # at most 3 clutches of each layout's candidates
    expected = sum(sum(comb(len(clutch_candidates(lay)), j) for j in range(4)) for lay in layouts)
    assert space.n_designs == expected == 48
    members = [d for c in space.classes for d in c.members] + list(space.empty)
    assert len(members) == space.n_designs and len({d.name for d in members}) == space.n_designs
    assert all(isinstance(c, DesignClass) and isinstance(d, DesignRecord) for c in space.classes for d in c.members)


def test_a_class_is_one_set_of_useful_kinematics_and_its_mode_types(space):
    for cls in space.classes[:12]:
        members = cls.members
        assert members == sorted(members, key=lambda d: (len(d.clutches), -d.idle_gears, d.name))
        assert cls.representative is members[0]
        topo = cls.representative.to_topology()
        assert len(topo.clutches) == len(cls.representative.clutches)
        useful = classify_topology(topo).useful()
        types = {s.mode_type for s in useful} | {s.engine_off_type for s in useful if s.engine_off_type}
        assert types == set(cls.mode_types)
    keys = space.distinct_keys()
    assert keys == sorted(set(keys)) and set(keys) == {k for c in space.classes for k in c.keys}


def test_a_requirement_keeps_only_the_designs_that_reach_it(space):
    two_ev = build_space(make_screen_spec(1, mg2_on_output=True, reach="2ev"))
    assert 0 < two_ev.n_designs < space.n_designs
    assert all(1 in c.mode_types for c in two_ev.classes)
    assert build_space(make_screen_spec(1, mg2_on_output=True, reach="series")).n_designs == 0  # one PG has no series


def test_disconnect_clutches_put_each_components_node_on_its_own_shaft():
    layout = unique_layouts(1, "mg2")[0]  # e=R1 mg1=C1 mg2=S1 out=S1: output and MG2 share a node
    shafts = disconnect_shafts(layout)
    assert [name for _, name in shafts] == ["OUT", "ENG", "MG1"]  # MG2 rides with the output
    cands = disconnect_candidates(layout)
    # one clutch per shaft to its home node, then the brake on the output's home node (ground is element 3)
    assert cands == tuple((home, 4 + j) for j, (home, _) in enumerate(shafts)) + ((layout.output, 3),)
    names = [element_name(c, 1, shafts) for c in cands]
    assert names == ["S1-OUT", "R1-ENG", "C1-MG1", "S1-gnd"]
    with_disconnects = build_space(make_screen_spec(1, mg2_on_output=True, disconnects=True))
    assert with_disconnects.n_designs > 48


def test_all_ratio_orders_add_every_gear_order_of_each_layout():
    spec = make_screen_spec(2, layouts=(0, 57), ratio_orders="all")
    base = unique_layouts(2, "none")
    assert len(space_layouts(spec)) == sum(len(gear_orders(base[i])) for i in (0, 57))
    assert space_layouts(make_screen_spec(2, layouts=(0, 57))) == [base[0], base[57]]
    # equal ratios: every gear order is the same design
    same = make_screen_spec(2, layouts=(0, 57), ratio="2.6,2.6", ratio_orders="all")
    assert space_layouts(same) == [base[0], base[57]]
    assert RATIO_ORDERS == ("canonical", "all")


@pytest.mark.parametrize("kwargs, match", [
    ({"max_clutches": -1}, "non-negative integer"),
    ({"max_clutches": True}, "non-negative integer"),
    ({"ratio_orders": "some"}, "ratio-orders"),
])
def test_bad_specs_are_refused(kwargs, match):
    with pytest.raises(EnumerationError, match=match):
        make_screen_spec(1, mg2_on_output=True, **kwargs)


def test_idle_gears_found_once_per_state_equal_those_found_per_design():
    """``gear_idle`` keeps each state's key without a gear across the layout's designs: the same counts as
    the keys without each gear computed for every design on its own."""
    from itertools import combinations

    from hevpg_modes.design.screening.space import _element_rows, _LayoutStates
    from hevpg_modes.gears.state_keys import column_space_key

    spec = make_screen_spec(2, links=1, ratio=2, max_clutches=3, layouts=(0, 5, 11))
    built = build_space(spec)
    by_name = {d.name: d.idle_gears for c in built.classes for d in c.members}
    assert any(by_name.values()) and not all(by_name.values())  # both kinds occur
    for layout in space_layouts(spec):
        for cls in built.classes:
            for d in cls.members:
                if d.layout != layout:
                    continue
                fresh = _LayoutStates(spec, layout)
                subset = tuple(fresh.cands.index(c) for c in d.clutches)
                comps = tuple(fresh.shaft_of[c] if c in d.detached else c for c in layout.components)
                useful, keys = [], set()
                for r in range(len(subset) + 1):
                    for sub in combinations(subset, r):
                        labels = fresh.partition(sub)
                        key, _ = fresh.state(labels, comps)
                        if key is not None and key not in keys:
                            keys.add(key)
                            useful.append((labels, comps, key))
                # Gear p is idle when dropping it changes the key of none of the useful states.
                idle = sum(all(column_space_key(tuple(_element_rows(labels, spec.enumeration.ratios, layout.n_pgs,
                                                                     p)[c] for c in comps)) == key
                               for labels, comps, key in useful) for p in range(layout.n_pgs))
                assert idle == by_name[d.name]
