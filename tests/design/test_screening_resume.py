"""A screening's space built in chunks on an executor, checkpointed, resumed; its estimates, progress and limits."""

from __future__ import annotations

import pickle
import shutil

import pytest

import hevpg_modes.design.screening.branch as branch
import hevpg_modes.design.screening.space as space_module
from hevpg_modes.base.request_size import SCREEN_DESIGN_BYTES, size_limits
from hevpg_modes.base.run_control import make_pool, stop_pool
from hevpg_modes.cli import main
from hevpg_modes.cycles.drive_cycle import DriveCycle, load_cycle
from hevpg_modes.design.screening import make_screen_spec, screen
from hevpg_modes.design.screening.result import ResultStore
from hevpg_modes.design.screening.runner import Runner
from hevpg_modes.design.screening.space import (
    SpaceMerger,
    build_space,
    chunk_designs,
    design_count,
    space_chunks,
    space_layouts,
)
from hevpg_modes.errors import RequestTooLargeError

SPEC = make_screen_spec(1, either_mg_on_output=True)  # 12 layouts, 96 designs


@pytest.fixture(scope="module")
def short_cycle():
    """The first 30 s of US06: a fraction of a second per DP."""
    us06 = load_cycle("us06")
    return DriveCycle("us06-30", us06.time_s[:31], us06.speed_m_s[:31])


def _signature(space):
    """Everything of a space that a screening reads, in its order."""
    return ([(c.keys, c.mode_types, [(m.name, m.idle_gears, m.detached) for m in c.members]) for c in space.classes],
            [m.name for m in space.empty], space.n_designs)


@pytest.fixture(scope="module")
def serial():
    return build_space(SPEC, chunk=1000)  # one chunk: the build of every layout in one task


def test_the_chunked_build_on_a_process_pool_is_the_serial_build(serial):
    pool = make_pool(2)
    try:
        done = []
        parallel = build_space(SPEC, done.append, executor=pool, in_flight=2, chunk=3)
    finally:
        stop_pool(pool, wait=True)
    assert _signature(parallel) == _signature(serial)
    assert done == [3, 6, 9, 12]  # layouts done after each of the 4 chunks, in order
    # keys met in several chunks are one object: the classes share them
    first = {}
    for cls in parallel.classes:
        for k in cls.keys:
            assert first.setdefault(k, k) is k


def test_design_count_counts_the_clutch_sets_without_classifying_them(serial):
    assert design_count(SPEC, space_layouts(SPEC)) == serial.n_designs == 96
    with_disconnects = make_screen_spec(1, mg2_on_output=True, disconnects=True)
    assert design_count(with_disconnects, space_layouts(with_disconnects)) == build_space(with_disconnects).n_designs


def test_chunks_merged_in_order_give_the_serial_order(serial):
    merger = SpaceMerger(SPEC)
    for layouts in space_chunks(space_layouts(SPEC), 5):
        merger.add(chunk_designs(SPEC, layouts))
    assert _signature(merger.space()) == _signature(serial)


class _Interrupted(Exception):
    pass


def test_an_interrupted_build_resumes_after_its_last_saved_chunk(tmp_path, serial, monkeypatch):
    store = ResultStore(tmp_path, SPEC, [load_cycle("us06")], [1.0], "sustain", 0.0, "default")
    saved = []
    real_save = store.save_space_part

    def save_then_stop(index, part):
        real_save(index, part)
        saved.append(index)
        if len(saved) == 2:
            raise _Interrupted

    monkeypatch.setattr(store, "save_space_part", save_then_stop)
    with pytest.raises(_Interrupted):
        build_space(SPEC, checkpoint=store, chunk=3)
    assert sorted(p.name for p in store.parts_dir.iterdir()) == ["part-000000.pkl", "part-000001.pkl"]
    assert not store.space_path.exists()
    monkeypatch.undo()
    calls = []

    def counted(spec, layouts):
        calls.append(len(layouts))
        return chunk_designs(spec, layouts)

    monkeypatch.setattr(space_module, "chunk_designs", counted)
    resumed = build_space(SPEC, checkpoint=store, chunk=3)
    assert calls == [3, 3]  # only the two chunks not saved
    assert _signature(resumed) == _signature(serial)
    assert store.space_path.exists() and not store.parts_dir.exists()  # the finished space replaces its chunks
    calls.clear()
    assert _signature(build_space(SPEC, checkpoint=store, chunk=3)) == _signature(serial) and calls == []


def test_a_given_space_is_what_prepare_variant_uses(serial, short_cycle, monkeypatch):
    from hevpg_modes.components.params import load_powertrain
    from hevpg_modes.design.objective import Objective
    from hevpg_modes.energy.dp.options import DPOptions

    def must_not_run(*args, **kwargs):
        raise AssertionError("build_space called although the space was given")

    monkeypatch.setattr(branch, "build_space", must_not_run)
    var = branch.prepare_variant(SPEC, [short_cycle], Objective(), DPOptions(), load_powertrain(), Runner(None, False),
                                 None, 1, space=serial)
    assert var.space is serial


def test_a_resumed_screening_redoes_no_finished_phase_and_gives_the_same_rows(tmp_path, short_cycle, monkeypatch):
    lines: list[str] = []
    first = screen(SPEC, [short_cycle], top=3, presets=False, out_dir=tmp_path, log=lines.append)
    text = "\n".join(lines)
    for phase in ("layouts:", "space: 12 layouts, 96 designs", "space: 96 designs, 96 classes", "keys:",
                  "modes: ", "then the bounds of 96 classes", "bounds: 96 classes"):
        assert phase in text

    def must_not_run(*args, **kwargs):
        raise AssertionError("a finished phase ran again")

    monkeypatch.setattr(space_module, "chunk_designs", must_not_run)
    monkeypatch.setattr(branch, "key_relations", must_not_run)
    monkeypatch.setattr(branch, "summarise_and_store", must_not_run)
    monkeypatch.setattr(branch, "dp_design", must_not_run)
    again = screen(SPEC, [short_cycle], top=3, presets=False, out_dir=tmp_path)
    assert again.rows == first.rows and again.counts["dp_runs"] == first.counts["dp_runs"]


def test_a_space_above_the_memory_limit_is_refused_before_any_work(short_cycle, monkeypatch):
    monkeypatch.setattr(space_module, "chunk_designs", lambda *a: pytest.fail("built a refused space"))
    limit = 95 * SCREEN_DESIGN_BYTES / 2**30  # one design short of the 96
    with size_limits(memory_gib=limit), pytest.raises(RequestTooLargeError, match="96 designs.*--max-memory-gib"):
        screen(SPEC, [short_cycle], top=3, presets=False)


def test_the_command_names_the_estimate_and_the_option_that_lifts_it(capsys):
    code = main(["screen", "--pgs", "2", "--links", "1", "--ratio", "1.43,2.69", "--ratio-orders", "all",
                 "--clutches", "4", "--no-presets", "--max-memory-gib", "0.1"])
    err = capsys.readouterr().err
    assert code == 2
    assert "1,080 layouts" in err and "416,880 designs" in err and "--max-memory-gib N" in err
    assert err.count("error") == 1


def test_the_runner_writes_each_phase_estimate_and_counts_batches_on_one_bar():
    lines: list[str] = []
    runner = Runner(None, True, lines.append, lambda desc, tasks: f"{desc}: {len(tasks)} tasks")
    runner.expect("DP", 5)
    assert runner.map(pow, [(2, 3), (3, 2)], "DP") == [8, 9]
    assert runner.map(pow, [(2, 1)], "DP") == [2]
    assert runner._bars["DP"].n == 3 and lines == ["DP: 2 tasks", "DP: 1 tasks"]
    runner.close()
    assert runner._bars == {}
    silent = Runner(None, False)
    silent.note("nothing")  # no log: nothing written, no error
    assert silent.map(abs, [(-1,)], "x") == [1]


def test_a_space_whose_mode_summaries_exceed_the_memory_limit_is_refused_before_the_mode_phase(short_cycle,
                                                                                              monkeypatch):
    from hevpg_modes.base.request_size import SCREEN_MODE_STEP_BYTES, check_screen_modes_size

    monkeypatch.setattr(branch, "summarise_and_store", lambda *a: pytest.fail("summarised a refused space"))
    steps = short_cycle.n_steps
    # Room for the 96 designs and the summaries of 61 of the space's 62 distinct modes over the cycle's steps.
    limit = (96 * SCREEN_DESIGN_BYTES + 61 * steps * SCREEN_MODE_STEP_BYTES) / 2**30
    with size_limits(memory_gib=limit), pytest.raises(RequestTooLargeError,
                                                      match=f"62 distinct modes over {steps} cycle steps.*--part I/N"):
        screen(SPEC, [short_cycle], top=3, presets=False, mode_cache="off")
    limit = (96 * SCREEN_DESIGN_BYTES + 62 * steps * SCREEN_MODE_STEP_BYTES) / 2**30
    with size_limits(memory_gib=limit):
        check_screen_modes_size(96, 62, steps, "the space")  # room for exactly the 62: no error
        with pytest.raises(RequestTooLargeError):
            check_screen_modes_size(96, 63, steps, "the space")


def _checkpoint_summaries(out_dir):
    """The summaries the resume folder's modes.pkl holds (None where it leaves them to the mode cache)."""
    [path] = list(out_dir.glob(".screen-*/modes.pkl"))
    per_key = pickle.loads(path.read_bytes())
    return [s for rows in per_key.values() for _rk, _on, _mt, s in rows]


def test_with_the_mode_cache_the_checkpoint_keeps_no_second_copy_of_the_summaries(tmp_path, short_cycle,
                                                                                 monkeypatch):
    """The resume folder leaves the summaries to the cache (a 3-PG part's are 4.6 GB); a resume reads them there,
    and a resume after the cache was cleared computes them again and gives the same rows."""
    cache = tmp_path / "cache"
    first = screen(SPEC, [short_cycle], top=3, presets=False, out_dir=tmp_path / "run", mode_cache=cache)
    assert all(s is None for s in _checkpoint_summaries(tmp_path / "run"))
    summarised = []
    real = branch.summarise_and_store
    monkeypatch.setattr(branch, "summarise_and_store", lambda *a: summarised.append(1) or real(*a))
    again = screen(SPEC, [short_cycle], top=3, presets=False, out_dir=tmp_path / "run", mode_cache=cache)
    assert again.rows == first.rows and not summarised  # read from the cache, none computed
    shutil.rmtree(cache)
    cleared = screen(SPEC, [short_cycle], top=3, presets=False, out_dir=tmp_path / "run", mode_cache=cache)
    assert cleared.rows == first.rows and summarised  # computed again: the checkpoint alone lacks them
    # without the cache the checkpoint is the only copy, so it keeps them
    screen(SPEC, [short_cycle], top=3, presets=False, out_dir=tmp_path / "off", mode_cache="off")
    assert all(s is not None for s in _checkpoint_summaries(tmp_path / "off"))


def test_the_dp_estimate_grows_with_the_modes_of_the_classes_dp_ed_first(short_cycle):
    from hevpg_modes.design.screening import run as screen_run

    lines: list[str] = []
    screen(SPEC, [short_cycle], top=3, presets=False, mode_cache="off", log=lines.append)
    [line] = [t for t in lines if t.startswith("bounds:")]
    n_modes = int(line.split(": ")[-1].split()[0])
    each = float(line.split("about ")[-1].split(" s each")[0])
    assert n_modes >= 2 and "3 at a time" in line  # the window of the default one process: n_batch 4
    assert each == pytest.approx(screen_run._DP_CPU_S_PER_MODE_STEP * short_cycle.n_steps * n_modes, abs=0.051)
