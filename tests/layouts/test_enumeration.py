"""Exhaustive enumeration (issue 3): counts, isomorphism, partitions, exact agreement with classify_state."""

from __future__ import annotations

import json
import random
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from fractions import Fraction
from itertools import combinations, permutations
from math import comb, factorial, perm

import pandas as pd
import pytest
import sympy as sp

import hevpg_modes.layouts.layout as lay
from hevpg_modes.cli import main
from hevpg_modes.errors import EnumerationError
from hevpg_modes.gears.classify import USEFUL, classify_state, classify_topology
from hevpg_modes.gears.dynamics import kinematics
from hevpg_modes.gears.exact_linalg import to_int_row as _to_int_row
from hevpg_modes.gears.state_keys import classify_key, column_space_key
from hevpg_modes.gears.topology import load_topology, make_topology
from hevpg_modes.io.outputs import enumeration as enumeration_files
from hevpg_modes.layouts import enumeration
from hevpg_modes.layouts import filters as design_rules
from hevpg_modes.layouts.identity import layout_classes_networkx


@pytest.fixture(scope="module")
def result_1pg():
    return enumeration.run_enumeration(enumeration.make_spec(1, mg2_on_output=True))


@pytest.fixture(scope="module")
def result_2pg():
    return enumeration.run_enumeration(enumeration.make_spec(2))


@pytest.fixture(scope="module")
def result_2pg_mg2():
    return enumeration.run_enumeration(enumeration.make_spec(2, mg2_on_output=True))


# ---------------------------------------------------------------------------
# layout counts
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "n, share, expected",
    [
        (1, "mg2", 6),  # thesis: "up to 6 topologies" for 1PG with MG2 on the output
        (1, "either", 12),  # thesis: "up to 12"
        (2, "none", 360),  # P(6, 4)
        (3, "none", 3024),  # P(9, 4), the thesis's 3024 (Zhuang et al.)
        (2, "mg2", 120),  # P(6, 3)
        (3, "mg2", 504),  # P(9, 3)
    ],
    ids=["1PG-mg2", "1PG-either", "2PG", "3PG", "2PG-mg2", "3PG-mg2"],
)
def test_labelled_layout_counts(n, share, expected):
    layouts = lay.labelled_layouts(n, share)
    assert len(layouts) == expected
    assert len(set(layouts)) == expected
    formula = perm(3 * n, 4) if share == "none" else perm(3 * n, 3) * (2 if share == "either" else 1)
    assert formula == expected


def _burnside(n: int, share: str) -> int:
    """Orbits of S_n on labelled layouts (no links), by Burnside's lemma.

    A PG permutation fixes a layout only if every component sits on a PG the
    permutation fixes (a moved PG's node goes to another PG's node).  So the
    layouts fixed by a permutation with f fixed PGs are those on the 3f nodes
    of the fixed PGs.
    """
    total = 0
    for p in permutations(range(n)):
        f = sum(1 for i, j in enumerate(p) if i == j)
        nodes = 3 * f
        total += perm(nodes, 4) if share == "none" else perm(nodes, 3) * (2 if share == "either" else 1)
    return total // factorial(n)


@pytest.mark.parametrize(
    "n, share, expected",
    [(1, "mg2", 6), (1, "either", 12), (2, "none", 180), (2, "mg2", 60), (3, "none", 504), (3, "mg2", 87)],
    ids=["1PG-mg2", "1PG-either", "2PG", "2PG-mg2", "3PG", "3PG-mg2"],
)
def test_unique_layout_counts(n, share, expected):
    assert len(lay.unique_layouts(n, share)) == expected == _burnside(n, share)


def _orbits_brute_force(layouts):
    """Classes of layouts under every PG relabelling, by applying all of them."""
    index = {l: i for i, l in enumerate(layouts)}
    seen, classes = set(), []
    for l in layouts:
        if l in seen:
            continue
        orbit = {lay.relabel_layout(l, p) for p in permutations(range(l.n_pgs))}
        assert orbit <= set(index)
        seen |= orbit
        classes.append(frozenset(orbit))
    return set(classes)


@pytest.mark.parametrize(
    "n, share, links",
    [(1, "either", 0), (2, "none", 0), (2, "mg2", 0), (2, "mg2", 1), (3, "mg2", 0)],
    ids=["1PG", "2PG", "2PG-mg2", "2PG-mg2-1link", "3PG-mg2"],
)
def test_isomorphism_dedup_agrees_with_brute_force(n, share, links):
    layouts = lay.labelled_layouts(n, share, links)
    brute = _orbits_brute_force(layouts)
    nx_classes = {frozenset(c) for c in layout_classes_networkx(layouts)}
    canonical: dict = {}
    for l in layouts:
        canonical.setdefault(lay.canonical_layout(l), set()).add(l)
    assert nx_classes == brute
    assert {frozenset(c) for c in canonical.values()} == brute


@pytest.mark.slow
def test_isomorphism_dedup_3pg_full():
    layouts = lay.labelled_layouts(3, "none")
    brute = _orbits_brute_force(layouts)
    assert {frozenset(c) for c in layout_classes_networkx(layouts)} == brute
    assert len(brute) == 504


def test_links_layouts():
    # one link between two PGs: 9 node pairs, 5 shafts, P(5, 4) placements
    assert len(lay.valid_link_sets(2, 1)) == 9
    assert len(lay.labelled_layouts(2, "none", 1)) == 9 * perm(5, 4)
    # two links must form a matching between the gears (else a gear is locked)
    assert len(lay.valid_link_sets(2, 2)) == 18
    with pytest.raises(EnumerationError, match="--links needs --pgs 2"):
        lay.labelled_layouts(1, "mg2", 1)


# ---------------------------------------------------------------------------
# clutch candidates and partitions
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("n, expected", [(1, 3), (2, 16), (3, 38)], ids=["1PG", "2PG", "3PG"])
def test_candidate_count_thesis_eq_3_10(n, expected):
    # C(3n,2) node pairs + 3n brakes - 2n redundant lock-ups - 1 output brake
    assert comb(3 * n, 2) + 3 * n - 2 * n - 1 == expected == lay.candidate_count_formula(n)
    share = "mg2" if n == 1 else "none"
    for layout in lay.labelled_layouts(n, share):
        cands = lay.clutch_candidates(layout)
        assert len(cands) == expected
        ground = 3 * n
        assert (layout.output, ground) not in cands  # grounding the output is useless
        lockups = [c for c in cands if c[1] != ground and c[0] // 3 == c[1] // 3]
        assert lockups == [(3 * p, 3 * p + 1) for p in range(n)]  # one per PG: sun-ring


def _set_partitions(elements):
    if not elements:
        yield []
        return
    first, rest = elements[0], elements[1:]
    for part in _set_partitions(rest):
        for i in range(len(part)):
            yield part[:i] + [[first] + part[i]] + part[i + 1 :]
        yield [[first]] + part


def _labels(blocks, size):
    lab = [0] * size
    for b in blocks:
        for x in b:
            lab[x] = min(b)
    return tuple(lab)


def _closed(lab, n):
    return all(len({lab[3 * p], lab[3 * p + 1], lab[3 * p + 2]}) in (1, 3) for p in range(n))


def test_states_are_all_closed_partitions_2pg():
    n, ground = 2, 6
    layout = lay.Layout(2, output=1, engine=0, mg1=3, mg2=4)
    states = lay.reachable_states(layout.base_labels(), lay.clutch_candidates(layout), n)
    found = {lab for lab, _ in states}
    assert len(found) == len(states) == 198
    expected = set()
    for blocks in _set_partitions(list(range(7))):
        lab = _labels(blocks, 7)
        ground_block = [i for i in range(6) if lab[i] == lab[ground]]
        # without the output brake, the output cannot be the only node held
        if _closed(lab, n) and ground_block != [layout.output]:
            expected.add(lab)
    assert found == expected


def test_smallest_clutch_sets_against_brute_force():
    n = 2
    layout = lay.Layout(2, output=2, engine=4, mg1=0, mg2=5)
    cands = lay.clutch_candidates(layout)
    states = lay.reachable_states(layout.base_labels(), cands, n)
    best: dict = {}
    base = layout.base_labels()
    for k in range(len(cands) + 1):
        for subset in combinations(range(len(cands)), k):
            lab = base
            for c in subset:
                lab = lay.join(lab, *cands[c], n)
            if lab not in best:  # combinations come by size, then lexicographically
                best[lab] = subset
    assert dict(states) == best
    counts = [len(s) for _, s in states]
    assert counts == sorted(counts)


def test_max_clutches_bounds_the_states():
    spec = enumeration.make_spec(2, max_clutches=2)
    r = enumeration.classify_layout(spec, lay.unique_layouts(2)[0])
    assert r.counts["states"] == 1 + 16 + 71
    assert all(count <= 2 for _, count, _ in r.rows)


# ---------------------------------------------------------------------------
# exact fast path vs classify_state
# ---------------------------------------------------------------------------


def _int_K(K):
    cols = []
    for j in range(K.shape[1]):
        cols.append(_to_int_row([Fraction(int(sp.Rational(K[i, j]).p), int(sp.Rational(K[i, j]).q)) for i in range(4)]))
    return [tuple(c[i] for c in cols) for i in range(4)]


def _compare(state, kc):
    c = state.controls
    assert (kc.status, kc.dof, kc.mode_type, kc.mode_name) == (state.status, state.dof, state.mode_type, state.mode_name)
    assert kc.locked == tuple(state.locked.values())
    assert kc.coupled == tuple(state.coupled.values())
    if state.status == USEFUL:
        assert kc.free_speeds == (c.free_speeds if c else ())
        assert kc.free_torques == (c.free_torques if c else ())
        assert kc.engine_off_type == state.engine_off_type


def test_exact_path_agrees_on_random_states():
    rng = random.Random(20240611)
    n = 3
    nodes = [f"PG{p + 1}.{r}" for p in range(n) for r in "SRC"]
    pairs = list(combinations(nodes, 2)) + [(a, "ground") for a in nodes]
    useful = 0
    for _ in range(80):
        comps = rng.sample(nodes, 4)
        cm = dict(output=comps[0], engine=comps[1], mg1=comps[2], mg2=comps[0] if rng.random() < 0.3 else comps[3])
        chosen = rng.sample(pairs, rng.randint(0, 4))
        topo = make_topology(
            dict(
                name="t",
                gears=[dict(name=f"PG{p + 1}", ring_to_sun=rng.choice([2, 2.6, 2.63])) for p in range(n)],
                components=cm,
                clutches={f"c{i}": list(c) for i, c in enumerate(chosen)},
            )
        )
        state = classify_state(topo, topo.clutch_names)
        kc = classify_key(column_space_key(_int_K(kinematics(topo, topo.clutch_names).K)))
        _compare(state, kc)
        useful += state.status == USEFUL
    assert useful > 20


def _reclassify(spec, result, layout_result, labels):
    """classify_state on the Topology of a layout with the given clutch labels."""
    layout = layout_result.layout
    cands = {lay.candidate_name(c, layout.n_pgs): c for c in lay.clutch_candidates(layout)}
    out = []
    for text in labels:
        names = [] if text == "none" else text.split("+")
        topo = layout.to_topology([cands[n] for n in names], spec.ratios)
        out.append(classify_state(topo, names))
    return out


def test_useful_states_reclassify_identically_1pg(result_1pg):
    spec = result_1pg.spec
    checked = 0
    for r in result_1pg.results:
        states = _reclassify(spec, result_1pg, r, [t for t, _, _ in r.rows])
        for (_text, _count, kc), state in zip(r.rows, states):
            assert state.status == USEFUL
            assert (state.dof, state.mode_type) == (kc.dof, kc.mode_type)
            checked += 1
    assert checked == result_1pg.summary()["by_status"]["useful"] == 24


def test_useful_states_reclassify_identically_2pg_sample(result_2pg):
    spec = result_2pg.spec
    rng = random.Random(7)
    checked = 0
    for r in rng.sample(result_2pg.results, 10):
        rows = rng.sample(r.rows, min(8, len(r.rows)))
        for (_text, _count, kc), state in zip(rows, _reclassify(spec, result_2pg, r, [t for t, _, _ in rows])):
            assert state.status == USEFUL
            assert (state.dof, state.mode_type) == (kc.dof, kc.mode_type)
            _compare(state, kc)
            checked += 1
    assert checked >= 70


@pytest.mark.slow
def test_useful_states_reclassify_identically_2pg_all(result_2pg):
    spec = result_2pg.spec
    for r in result_2pg.results:
        for (_text, _count, kc), state in zip(r.rows, _reclassify(spec, result_2pg, r, [t for t, _, _ in r.rows])):
            assert state.status == USEFUL
            _compare(state, kc)


@pytest.mark.slow
def test_useful_states_reclassify_identically_3pg_sample():
    spec = enumeration.make_spec(3)
    rng = random.Random(3)
    layouts = rng.sample(lay.unique_layouts(3), 20)
    for layout in layouts:
        r = enumeration.classify_layout(spec, layout)
        rows = rng.sample(r.rows, min(40, len(r.rows)))
        for (_text, _count, kc), state in zip(rows, _reclassify(spec, None, r, [t for t, _, _ in rows])):
            assert state.status == USEFUL
            _compare(state, kc)


def test_redundancy_matches_classify_topology():
    """On a layout with a few candidate clutches, compare with classify_topology's screening over subsets."""
    rng = random.Random(11)
    spec = enumeration.make_spec(2)
    for layout in rng.sample(lay.unique_layouts(2), 3):
        cands = rng.sample(lay.clutch_candidates(layout), 5)
        cands = tuple(sorted(cands, key=lambda c: (c[1] == 6, c)))
        topo = layout.to_topology(cands, spec.ratios)
        classes = classify_topology(topo)
        # partitions of classify_topology's useful states, with their types
        lib = {}
        for s in classes.useful():
            lab = layout.base_labels()
            for name in s.clutches:
                a, b = next(c for c in cands if lay.candidate_name(c, 2) == name)
                lab = lay.join(lab, a, b, 2)
            lib.setdefault(lab, set()).add(s.mode_type)
        mine = {}
        for text, _, kc in enumeration.classify_layout(spec, layout, candidates=cands).rows:
            lab = layout.base_labels()
            for name in ([] if text == "none" else text.split("+")):
                a, b = next(c for c in cands if lay.candidate_name(c, 2) == name)
                lab = lay.join(lab, a, b, 2)
            assert lab not in mine
            mine[lab] = {kc.mode_type}
        assert mine == lib


# ---------------------------------------------------------------------------
# results, counts, API
# ---------------------------------------------------------------------------


def test_summary_1pg(result_1pg):
    s = result_1pg.summary()
    assert s == {
        "pgs": 1,
        "labelled_layouts": 6,
        "unique_layouts": 6,
        "clutch_candidates": 3,
        "states": 30,
        "by_status": {"useful": 24, "infeasible": 6, "redundant": 0},
        "by_type": {"1": 6, "2": 6, "3": 6, "9": 6},
    }


def test_summary_2pg(result_2pg):
    s = result_2pg.summary()
    assert (s["labelled_layouts"], s["unique_layouts"], s["clutch_candidates"]) == (360, 180, 16)
    assert s["states"] == 180 * 198
    assert sum(s["by_status"].values()) == s["states"]
    assert sum(s["by_type"].values()) == s["by_status"]["useful"]


def test_prius_layout_reaches_input_split(result_1pg):
    # thesis 1PG-1: engine C, MG1 S, MG2 + output R; no clutch -> input split (type 3)
    prius = next(r for r in result_1pg.results if r.layout.label == "e=C1 mg1=S1 mg2=R1 out=R1")
    types = {t: (c, kc.mode_type) for t, c, kc in prius.rows}
    assert types["none"] == (0, 3)
    assert types["C1-gnd"][1] == 1  # engine held: 2EV


def test_frame_and_table(result_2pg):
    frame = result_2pg.to_frame()
    assert list(frame.columns) == enumeration.ROW_COLUMNS
    assert len(frame) == result_2pg.summary()["by_status"]["useful"]
    assert frame["mode_type"].dtype == "Int64"
    split = frame[(frame["mode_type"] == 3) & (frame["n_clutches"] <= 1)]
    assert len(split) > 0 and set(split["dof"]) == {2}
    table = result_2pg.mode_table()
    assert len(table) == 180
    assert table["IS"].notna().sum() == result_2pg.by_type_layouts()["3"]


def test_executor_gives_identical_results(result_2pg_mg2):
    spec = enumeration.make_spec(2, mg2_on_output=True)
    serial = result_2pg_mg2
    with ThreadPoolExecutor(2) as ex:
        threaded = enumeration.run_enumeration(spec, executor=ex, chunk_size=7)
    assert serial.summary() == threaded.summary()
    pd.testing.assert_frame_equal(serial.to_frame(), threaded.to_frame())


@pytest.mark.slow
def test_process_pool_gives_identical_results():
    spec = enumeration.make_spec(2)
    serial = enumeration.run_enumeration(spec)
    with ProcessPoolExecutor(2) as ex:
        parallel = enumeration.run_enumeration(spec, executor=ex)
    assert serial.summary() == parallel.summary()
    pd.testing.assert_frame_equal(serial.to_frame(), parallel.to_frame())


def test_generic_ratios_make_relabelling_a_symmetry(result_2pg_mg2):
    # with distinct (generic) ratios a layout and its relabelled representative
    # reach the same types with the same clutch counts
    from collections import Counter

    spec = enumeration.make_spec(2, mg2_on_output=True)
    reps = {}
    for layout in lay.labelled_layouts(2, "mg2")[::3]:
        rep = lay.canonical_layout(layout)
        if rep not in reps:
            reps[rep] = Counter((kc.mode_type, c) for _, c, kc in enumeration.classify_layout(spec, rep).rows)
        mine = Counter((kc.mode_type, c) for _, c, kc in enumeration.classify_layout(spec, layout).rows)
        assert mine == reps[rep], layout.label
    # and the counts do not depend on the values of distinct ratios
    other = enumeration.run_enumeration(enumeration.make_spec(2, mg2_on_output=True, ratio="3.3,2.2")).summary()
    assert other == result_2pg_mg2.summary()


def test_equal_ratios_are_degenerate():
    # two gears joined sun-sun and ring-ring: with equal ratios their carriers
    # turn together (one lever), with distinct ratios a 4-shaft compound split
    layout = lay.Layout(2, output=0, engine=2, mg1=5, mg2=1)
    assert layout.label == "e=C1 mg1=C2 mg2=R1 out=S1"
    generic = {t: kc for t, _, kc in enumeration.classify_layout(enumeration.make_spec(2), layout).rows}
    equal = {t: kc for t, _, kc in enumeration.classify_layout(enumeration.make_spec(2, ratio=2.6), layout).rows}
    assert (generic["S1-S2+R1-R2"].dof, generic["S1-S2+R1-R2"].mode_type) == (2, 5)
    assert "S1-S2+R1-R2" not in equal  # same K as S1-S2 alone? no: as a state with fewer clutches
    topo = layout.to_topology([(0, 3), (1, 4)], enumeration.make_spec(2, ratio=2.6).ratios)
    assert classify_state(topo, ["S1-S2", "R1-R2"]).fixed_ratios.get("engine/mg1") == 1


def test_max_dof_makes_high_dof_states_infeasible(result_2pg_mg2):
    base = result_2pg_mg2.summary()
    low = enumeration.run_enumeration(enumeration.make_spec(2, mg2_on_output=True, max_dof=1)).summary()
    assert low["states"] == base["states"]
    assert set(low["by_type"]) <= {"1", "2", "4", "9", "14"}
    assert low["by_status"]["infeasible"] > base["by_status"]["infeasible"]


def test_ratio_option():
    spec = enumeration.make_spec(2, ratio="2.6,2.63")
    assert spec.ratios == ((13, 5), (263, 100))
    assert enumeration.make_spec(3, ratio=2).ratios == ((2, 1),) * 3
    with pytest.raises(EnumerationError, match="ratio"):
        enumeration.make_spec(2, ratio="0.5")
    with pytest.raises(EnumerationError, match="give one ratio or 2 ratios"):
        enumeration.make_spec(2, ratio="2,3,4")


def test_bad_requests():
    with pytest.raises(EnumerationError, match="--mg2-on-output"):
        enumeration.make_spec(1)
    with pytest.raises(EnumerationError, match="positive integer"):
        enumeration.make_spec(0)
    with pytest.raises(EnumerationError, match="unknown mode type"):
        design_rules.parse_requirements("ev,warp-drive")


def test_parse_requirements():
    assert design_rules.parse_requirements("ev,input-split,fixed-gear") == (
        frozenset({1, 4, 11}),
        frozenset({3}),
        frozenset({2, 9, 14}),
    )
    assert design_rules.parse_requirements("4|1, input split, 9") == (frozenset({1, 4}), frozenset({3}), frozenset({9}))


# ---------------------------------------------------------------------------
# designs
# ---------------------------------------------------------------------------


def test_designs_are_valid_topologies(tmp_path):
    spec = enumeration.make_spec(2, mg2_on_output=True)
    designs = enumeration.find_designs(spec, "ev,input-split,fixed-gear", max_clutches=3, limit_per_layout=1)
    assert designs
    assert all(len(d.clutches) <= 3 for d in designs)
    paths = enumeration_files.save_designs(designs[:4], tmp_path)
    reqs = design_rules.parse_requirements("ev,input-split,fixed-gear")
    for path in paths:
        classes = classify_topology(load_topology(path))
        types = {s.mode_type for s in classes.useful()}
        assert all(types & req for req in reqs), (path.name, types)


def test_designs_minimal_clutches():
    # the Prius layout reaches EV (2EV with the engine held) and input split with one clutch
    spec = enumeration.make_spec(1, mg2_on_output=True)
    designs = enumeration.find_designs(spec, "2ev,input-split", max_clutches=2)
    prius = [d for d in designs if d.layout.label == "e=C1 mg1=S1 mg2=R1 out=R1"]
    assert len(prius) == 1 and [lay.candidate_name(c, 1) for c in prius[0].clutches] == ["C1-gnd"]


def test_designs_with_engine_off_modes():
    # with engine-off operation counted, the Prius layout needs no clutch for 1EV + input split
    spec = enumeration.make_spec(1, mg2_on_output=True)
    designs = enumeration.find_designs(spec, "1ev,input-split", max_clutches=1, engine_off=True)
    prius = [d for d in designs if d.layout.label == "e=C1 mg1=S1 mg2=R1 out=R1"]
    assert len(prius) == 1 and prius[0].clutches == ()
    ev = prius[0].states[0]
    assert ev[2] == 4 and ev[3] is True
    topo = prius[0].to_topology()
    state = classify_topology(topo).state(())
    assert (state.mode_type, state.engine_off_type) == (3, 4)
    assert enumeration.find_designs(spec, "1ev,input-split", max_clutches=1) == [] or all(
        d.layout.label != prius[0].layout.label or d.clutches for d in enumeration.find_designs(spec, "1ev,input-split", 1)
    )


# ---------------------------------------------------------------------------
# output files, resume, CLI
# ---------------------------------------------------------------------------


def test_resume_after_interruption(tmp_path, result_2pg_mg2):
    spec = enumeration.make_spec(2, mg2_on_output=True)
    out = tmp_path / "rows.csv"

    class Stop(Exception):
        pass

    calls = {"n": 0}

    def stop_after_three(k):
        calls["n"] += 1
        if calls["n"] == 3:
            raise Stop

    with pytest.raises(Stop):
        enumeration.run_enumeration(spec, writer=enumeration_files.ResultWriter(out, spec), progress=stop_after_three, chunk_size=5)
    assert not out.exists() and (tmp_path / "rows.csv.partial").exists()
    writer = enumeration_files.ResultWriter(out, spec)
    assert len(writer.done) == 15
    resumed = enumeration.run_enumeration(spec, writer=writer, chunk_size=5)
    full = result_2pg_mg2
    assert resumed.summary() == full.summary()
    assert not (tmp_path / "rows.csv.partial").exists()
    pd.testing.assert_frame_equal(pd.read_csv(out), pd.read_csv(_write_csv(full.to_frame(), tmp_path / "ref.csv")))
    # another request cannot resume this folder
    (tmp_path / "rows.csv.partial").mkdir()
    (tmp_path / "rows.csv.partial" / "spec.json").write_text(json.dumps({"other": 1}))
    with pytest.raises(EnumerationError, match="another request"):
        enumeration_files.ResultWriter(out, spec)


def _write_csv(frame, path):
    frame.to_csv(path, index=False)
    return path


def test_parquet_needs_an_engine(tmp_path, monkeypatch):
    monkeypatch.setattr(enumeration_files, "parquet_engine", lambda: None)
    with pytest.raises(EnumerationError, match="pip install pyarrow"):
        enumeration_files.ResultWriter(tmp_path / "rows.parquet", enumeration.make_spec(2))
    with pytest.raises(EnumerationError, match=r"\.csv or \.parquet"):
        enumeration_files.ResultWriter(tmp_path / "rows.txt", enumeration.make_spec(2))


def test_cli_json(capsys):
    assert main(["enumerate", "--pgs", "1", "--mg2-on-output", "--json", "--no-progress", "--workers", "1"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert list(data) == ["schema_version", "pgs", "labelled_layouts", "unique_layouts", "clutch_candidates", "states",
                          "by_status", "by_type", "layouts_by_type"]
    assert list(data["by_status"]) == ["useful", "infeasible", "redundant"]
    assert data["labelled_layouts"] == 6 and data["clutch_candidates"] == 3


def test_cli_table_and_out(capsys, tmp_path, result_2pg_mg2):
    out = tmp_path / "r.csv"
    args = ["enumerate", "--pgs", "2", "--mg2-on-output", "--table", "--no-progress", "--workers", "1", "--out", str(out)]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "Mode classification table" in text and "e=" in text
    frame = pd.read_csv(out)
    assert len(frame) == result_2pg_mg2.summary()["by_status"]["useful"]


def test_cli_reach_saves_yaml(capsys, tmp_path):
    args = ["enumerate", "--pgs", "1", "--mg2-on-output", "--reach", "2ev,input-split", "--design-clutches", "1",
            "--save-designs", str(tmp_path), "--no-progress", "--workers", "1"]
    assert main(args) == 0
    assert "Designs reaching" in capsys.readouterr().out
    files = sorted(tmp_path.glob("*.yaml"))
    assert files
    assert main(["modes", str(files[0]), "--json"]) == 0


def test_cli_errors(capsys):
    assert main(["enumerate", "--pgs", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "EnumerationError" in err and "--mg2-on-output" in err and "Traceback" not in err
    assert main(["enumerate", "--pgs", "2", "--reach", "hyperdrive", "--no-progress"]) == 2
    assert "unknown mode type" in capsys.readouterr().err


@pytest.mark.parametrize("n_pgs, links", [(2, 1), (2, 2), (3, 2)])
def test_the_canonical_layout_is_the_smallest_relabelled_image(n_pgs, links):
    """relabel_layout and canonical_layout find the shafts once; they must agree with relabelling written out."""
    from itertools import permutations

    def relabelled(layout, perm):  # the relabelling written out: the shafts found again on the new links
        def m(i):
            return 3 * perm[i // 3] + i % 3

        new_links = tuple(sorted((min(m(a), m(b)), max(m(a), m(b))) for a, b in layout.links))
        first = {i: shaft[0] for shaft in lay.shaft_groups(new_links, n_pgs) for i in shaft}
        comps = [first[m(i)] for i in layout.components]
        return lay.Layout(n_pgs, *comps, new_links)

    layouts = lay.labelled_layouts(n_pgs, "none", links)[::7]
    for layout in layouts:
        images = [relabelled(layout, p) for p in permutations(range(n_pgs))]
        assert [lay.relabel_layout(layout, p) for p in permutations(range(n_pgs))] == images
        assert lay.canonical_layout(layout) == min(images, key=lay.layout_encoding)


def test_the_layout_listing_is_computed_once_and_handed_out_as_a_new_list():
    first = lay.unique_layouts(2, "none", 1)
    first.clear()
    assert len(lay.unique_layouts(2, "none", 1)) == len(lay.unique_layouts(2, "none", 1)) > 0
