"""The persistent per-mode cache (design.screening.mode_store): keys, reuse, damaged files, clearing."""

import pickle
import warnings
from dataclasses import replace as dc_replace
from types import SimpleNamespace

import numpy as np
import pytest

import hevpg_modes.design.screening.mode_store as ms
from hevpg_modes.cli import main
from hevpg_modes.components.params import load_powertrain
from hevpg_modes.cycles.drive_cycle import DriveCycle, load_cycle
from hevpg_modes.design.screening import make_screen_spec, screen
from hevpg_modes.design.screening.mode_store import (
    CACHE_ENV,
    ModeStore,
    clear_mode_cache,
    default_cache_dir,
    open_mode_store,
    resolve_mode_cache,
)
from hevpg_modes.design.screening.modes_cache import (
    distinct_demands,
    mode_summary,
    reference_mode_summary,
    relation_key,
    summary_inputs,
)
from hevpg_modes.energy.operating_modes import modes_for


@pytest.fixture(scope="module")
def cycle():
    us06 = load_cycle("us06")
    return DriveCycle("us06-0-60", us06.time_s[:61], us06.speed_m_s[:61])


@pytest.fixture
def counted(first_args):
    """Count the modes the worker task computes (the cache's misses)."""
    return first_args(ms, "summarise_modes")


def _ranking(res):
    return [(r["design"], r["total_fuel_g"], r["lower_bound_g"], r["status"]) for r in res.rows]


SPEC = dict(n_pgs=2, layouts=(0, 57), max_clutches=2)


def test_second_screen_computes_no_mode_and_ranks_the_same(tmp_path, cycle, counted):
    spec = make_screen_spec(SPEC["n_pgs"], layouts=SPEC["layouts"], max_clutches=SPEC["max_clutches"])
    plain = screen(spec, [cycle], top=2, presets=False, mode_cache="off")
    n_modes = len(counted)
    assert n_modes == plain.counts["distinct_modes"] > 0
    first = screen(spec, [cycle], top=2, presets=False, mode_cache=tmp_path)
    assert len(counted) == 2 * n_modes  # a cold cache computes every mode
    assert list((tmp_path).glob("ctx-*/*.pkl"))
    second = screen(spec, [cycle], top=3, presets=False, mode_cache=tmp_path)  # another --top
    assert len(counted) == 2 * n_modes  # ... and a warm one none
    assert _ranking(first) == _ranking(plain)
    assert _ranking(second)[:2] == _ranking(first)[:2]
    # an overlapping space (one layout of the two): every mode is in the cache
    sub = screen(make_screen_spec(2, layouts=(0,), max_clutches=2), [cycle], top=2, presets=False, mode_cache=tmp_path)
    assert len(counted) == 2 * n_modes and sub.rows


def test_a_different_context_is_computed_anew(tmp_path, cycle, counted):
    spec = make_screen_spec(1, mg2_on_output=True, max_clutches=2)
    screen(spec, [cycle], top=2, presets=False, mode_cache=tmp_path)
    n = len(counted)
    screen(spec, [cycle], top=2, presets=False, mode_cache=tmp_path, grid="coarse")  # another grid
    assert len(counted) == 2 * n
    screen(spec, [cycle], top=2, presets=False, mode_cache=tmp_path, soc_final="free")  # other multipliers
    assert len(counted) == 3 * n
    other = DriveCycle("other", cycle.time_s, cycle.speed_m_s * 0.9)  # same name, other speeds
    screen(spec, [other], top=2, presets=False, mode_cache=tmp_path)
    assert len(counted) == 4 * n
    assert len({p.parent for p in tmp_path.glob("ctx-*/*.pkl")}) == 4


def test_damaged_files_are_skipped_with_a_warning_and_recomputed(tmp_path, cycle, counted):
    spec = make_screen_spec(1, mg2_on_output=True, max_clutches=2)
    first = screen(spec, [cycle], top=2, presets=False, mode_cache=tmp_path)
    n = len(counted)
    files = sorted(tmp_path.glob("ctx-*/*.pkl"))
    files[0].write_bytes(files[0].read_bytes()[:40])  # cut short, as by a crash without atomic writes
    with pytest.warns(RuntimeWarning, match="mode cache: ignoring unreadable"):
        again = screen(spec, [cycle], top=2, presets=False, mode_cache=tmp_path)
    assert 0 < len(counted) - n < n or (len(files) == 1 and len(counted) == 2 * n)
    assert _ranking(again) == _ranking(first)
    # recomputed and saved again: the third run computes nothing (the damaged file is overwritten or shadowed)
    before = len(counted)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        screen(spec, [cycle], top=2, presets=False, mode_cache=tmp_path)
    assert len(counted) == before


def test_store_round_trip_and_its_evaluated_count(tmp_path, cycle, powertrain):
    modes = modes_for("1PG-1")
    pt, grid, mus, demands = summary_inputs([cycle], "default", "sustain", powertrain)
    store = ModeStore(tmp_path, [cycle], demands, grid, mus, pt)
    rks = [relation_key(m) for m in modes]
    assert store.load(rks) == {}
    out = ms.summarise_and_store(modes, rks, [cycle], "default", "sustain", pt, store)
    again = ModeStore(tmp_path, [cycle], demands, grid, mus, pt).load(rks)
    assert set(again) == set(rks)
    for rk, per_cycle in zip(rks, out):
        a, b = per_cycle[0], again[rk][0]
        for name in ("feasible", "lagrangian", "max_charge", "min_speed", "reference_ratio"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    # a changed component (the battery's capacity) is another context
    other = ModeStore(tmp_path, [cycle], demands, grid, mus, load_powertrain())
    assert other.dirs == store.dirs  # the same vehicle loaded again: the same key
    changed = pt.battery.__class__(**{**vars(pt.battery), "capacity_wh": pt.battery.capacity_wh * 2})
    pt2 = pt.__class__(**{**vars(pt), "battery": changed})
    assert ModeStore(tmp_path, [cycle], demands, grid, mus, pt2).dirs != store.dirs


def test_settings_clear_and_default_folder(tmp_path, monkeypatch, cycle, powertrain):
    assert resolve_mode_cache("off") is None and resolve_mode_cache(None) is None
    assert resolve_mode_cache(tmp_path) == tmp_path
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "root"))
    assert default_cache_dir() == tmp_path / "root" / "modes" == resolve_mode_cache("on")
    assert open_mode_store("off", [cycle], "default", "sustain", powertrain) is None
    store = open_mode_store(tmp_path / "c", [cycle], "default", "sustain", powertrain)
    modes = modes_for("1PG-1")[:2]
    ms.summarise_and_store(modes, [relation_key(m) for m in modes], [cycle], "default", "sustain", powertrain, store)
    (tmp_path / "c" / "keep.txt").write_text("not ours")
    assert clear_mode_cache(tmp_path / "c") == 1
    assert not list((tmp_path / "c").glob("ctx-*")) and (tmp_path / "c" / "keep.txt").exists()


def test_cli_mode_cache_options(tmp_path, cycle):
    cache = tmp_path / "cache"
    args = ["screen", "--pgs", "1", "--mg2-on-output", "--clutches", "1", "--cycle", "us06", "--grid", "coarse",
            "--transition-costs", "off", "--top", "1", "--no-presets", "--json", "--no-progress"]
    assert main(args + ["--mode-cache", str(cache)]) == 0
    assert list(cache.glob("ctx-*/*.pkl"))
    assert main(args + ["--mode-cache", str(cache), "--clear-mode-cache"]) == 0
    assert list(cache.glob("ctx-*/*.pkl"))  # cleared, then filled again by the run
    (tmp_path / "file").write_text("x")
    assert main(args + ["--mode-cache", str(tmp_path / "file")]) != 0


def test_new_summaries_equal_the_reference_computation(powertrain):
    """mode_summary is the 0.2 computation (reference_mode_summary) made cheaper: the same values on every mode."""
    us06 = load_cycle("us06")
    pt, grid, mus, (demand,) = summary_inputs([us06], "default", "sustain", powertrain)
    modes = [m for name in ("1PG-1", "2PG-1", "THS-NHW20", "Volt2-5ET50") for m in modes_for(name)]
    assert len(modes) > 10
    cap = pt.battery.capacity_j
    for mode in modes:
        new = mode_summary(mode, pt, demand, grid, cap, mus)
        ref = reference_mode_summary(mode, pt, demand, grid, cap, mus)
        np.testing.assert_array_equal(new.feasible, ref.feasible)
        np.testing.assert_array_equal(new.max_charge, ref.max_charge)
        np.testing.assert_array_equal(new.reference_ratio, ref.reference_ratio)
        # the Lagrangian minima and smallest speeds: equal, or below by at most 1e-9 relative (still lower bounds)
        for name in ("lagrangian", "min_speed"):
            a, b = getattr(new, name), getattr(ref, name)
            with np.errstate(invalid="ignore"):  # inf - inf where both are inf (equal: the first test holds)
                close = np.abs(a - b) <= 1e-9 * np.abs(b)
            assert np.all((a == b) | ((a <= b) & close)), (mode.name, name)


def test_distinct_demands_by_bits_in_step_order():
    """Steps of bit-identical demand share one evaluation; 0.0 and -0.0 do not (their arithmetic may differ)."""
    speed = np.array([5.0, 0.0, 5.0, 0.0, -0.0, 7.0])
    torque = np.array([10.0, 0.0, 10.0, 0.0, 0.0, 10.0])
    first, inverse = distinct_demands(SimpleNamespace(output_speed_rad_s=speed, output_torque_demand_nm=torque))
    np.testing.assert_array_equal(first, [0, 1, 4, 5])  # first occurrences, in step order
    np.testing.assert_array_equal(inverse, [0, 1, 0, 1, 2, 3])
    np.testing.assert_array_equal(speed[first][inverse], speed)


def test_repeated_steps_summarised_once_give_each_step_its_own_values(powertrain):
    """A cycle whose steps repeat: the summary of every step equals that of the same step in a cycle without repeats."""
    us06 = load_cycle("us06")
    pt, grid, mus, (demand,) = summary_inputs([us06], "default", "sustain", powertrain)
    mode = modes_for("2PG-1")[0]
    cap = pt.battery.capacity_j
    steps = np.r_[np.arange(100, 130), np.arange(100, 130)[::-1]]  # every demand twice
    twice = dc_replace(demand, output_speed_rad_s=demand.output_speed_rad_s[steps],
                       output_torque_demand_nm=demand.output_torque_demand_nm[steps])
    got = mode_summary(mode, pt, twice, grid, cap, mus)
    ref = reference_mode_summary(mode, pt, twice, grid, cap, mus)
    np.testing.assert_array_equal(got.feasible, ref.feasible)
    np.testing.assert_array_equal(got.lagrangian, ref.lagrangian)
    np.testing.assert_array_equal(got.max_charge, ref.max_charge)
    np.testing.assert_array_equal(got.lagrangian[:, :30], got.lagrangian[:, 30:][:, ::-1])
    # the caller's distinct steps (summarise_modes computes them once per cycle) give the same summary
    given = mode_summary(mode, pt, twice, grid, cap, mus, distinct=distinct_demands(twice))
    np.testing.assert_array_equal(given.lagrangian, got.lagrangian)
    np.testing.assert_array_equal(given.min_speed, got.min_speed)


@pytest.fixture
def keys_computed(first_args):
    """Count the column-space keys whose modes the exact algebra derives (the key cache's misses)."""
    import hevpg_modes.design.screening.branch as branch

    return first_args(branch, "key_relations")


def test_a_second_screen_derives_no_key_and_ranks_the_same(tmp_path, cycle, keys_computed):
    spec = make_screen_spec(SPEC["n_pgs"], layouts=SPEC["layouts"], max_clutches=SPEC["max_clutches"])
    plain = screen(spec, [cycle], top=2, presets=False, mode_cache="off")
    n_keys = len(keys_computed)
    assert n_keys == len(set(keys_computed)) > 0
    first = screen(spec, [cycle], top=2, presets=False, mode_cache=tmp_path)
    assert len(keys_computed) == 2 * n_keys and list(tmp_path.glob("keys-*/*.pkl"))
    lines = []
    second = screen(spec, [cycle], top=3, presets=False, mode_cache=tmp_path, log=lines.append)
    assert len(keys_computed) == 2 * n_keys  # every key's modes read back
    assert f"keys: {n_keys:,} of {n_keys:,} column-space keys' modes from the mode cache" in lines
    assert _ranking(first) == _ranking(plain) and _ranking(second)[:2] == _ranking(first)[:2]
    # A wider space derives only its new keys.
    wider = make_screen_spec(SPEC["n_pgs"], layouts=SPEC["layouts"] + (3,), max_clutches=SPEC["max_clutches"])
    screen(wider, [cycle], top=2, presets=False, mode_cache=tmp_path)
    assert 0 < len(keys_computed) - 2 * n_keys < len(set(keys_computed))
    assert clear_mode_cache(tmp_path) > 0 and not list(tmp_path.glob("keys-*"))


def test_the_key_store_round_trips_and_its_context_follows_its_inputs(tmp_path, monkeypatch):
    from fractions import Fraction

    from hevpg_modes.design.screening.modes_cache import key_relations

    inertias = (Fraction(1), Fraction(2), Fraction(3), Fraction(4))
    keys = [((1, -20, -8, -2),), ((0, 1, 0, 0), (0, 0, 1, 0))]
    rows, modes = key_relations(keys, inertias, 2)
    store = ms.KeyStore(tmp_path, inertias, 2)
    assert store.load(keys) == {}
    store.save(keys, rows, modes)
    back = ms.KeyStore(tmp_path, inertias, 2).load(keys + [((0, 0, 0, 1),)])
    assert set(back) == set(keys) and store.computed == 2
    for k, r in zip(keys, rows):
        assert back[k][0] == r
        assert all(pickle.dumps(back[k][1][rk]) == pickle.dumps(modes[rk]) for rk, _, _ in r)
    assert ms.KeyStore(tmp_path, inertias, 1).dir != store.dir  # another max_dof
    assert ms.KeyStore(tmp_path, inertias[:3] + (Fraction(5),), 2).dir != store.dir  # other inertias
    monkeypatch.setattr(ms, "_KEY_CODE_MODULES", ms._KEY_CODE_MODULES[:-1])  # other code
    assert ms.KeyStore(tmp_path, inertias, 2).dir != store.dir
    monkeypatch.undo()
    path = next(store.dir.glob("*.pkl"))
    path.write_bytes(path.read_bytes()[:30])
    with pytest.warns(RuntimeWarning, match="mode cache: ignoring unreadable"):
        assert ms.KeyStore(tmp_path, inertias, 2).load(keys) == {}
