"""A space screened in parts and merged is the space screened whole: same certified top, ranks and class count."""

from __future__ import annotations

import gzip
import shutil

import pandas as pd
import pytest

from hevpg_modes.cycles.drive_cycle import DriveCycle, load_cycle
from hevpg_modes.design.screening import build_space, make_screen_spec, screen
from hevpg_modes.design.screening.space import space_part
from hevpg_modes.errors import EnumerationError, InputFileError
from hevpg_modes.io.outputs.merge import finished_parts, merge_parts, part_folder_name, write_merged
from hevpg_modes.io.outputs.report import certificate, read_screen_folder
from hevpg_modes.io.outputs.screening import write_screen

SPEC = make_screen_spec(2, layouts=tuple(range(12)), max_clutches=2)
TOP = 5


@pytest.fixture(scope="module")
def short_cycle():
    """The first 30 s of US06: a fraction of a second per DP."""
    us06 = load_cycle("us06")
    return DriveCycle("us06-30", us06.time_s[:31], us06.speed_m_s[:31])


@pytest.fixture(scope="module")
def runs(tmp_path_factory, short_cycle):
    """The whole space, and its three parts written as ``hevpg screen --part I/3 --out ROOT`` writes them."""
    root = tmp_path_factory.mktemp("parts")
    # A class in the middle of the space, ranked in both runs.
    ranked = build_space(SPEC).classes[7].representative.to_topology(SPEC.enumeration.ratios, name="ranked")
    kw = dict(top=TOP, presets=False, mode_cache="off", rank=[ranked])
    whole = screen(SPEC, [short_cycle], **kw)
    part_classes = 0
    for i in (1, 2, 3):
        part, n_layouts = space_part(SPEC, i, 3)
        res = screen(part, [short_cycle], **kw)
        part_classes += res.counts["design_classes"]
        res.part = {"index": i, "count": 3, "layouts": len(part.layouts), "layouts_of_space": n_layouts,
                    "top": TOP, "top_per_group": 1, "space": repr(SPEC)}
        write_screen(res, root / part_folder_name(i, 3), plots=False)
    return whole, root, part_classes


def test_parts_split_the_layouts_round_robin_and_cover_the_space():
    parts = [space_part(SPEC, i, 3)[0].layouts for i in (1, 2, 3)]
    assert parts == [(0, 3, 6, 9), (1, 4, 7, 10), (2, 5, 8, 11)]
    with pytest.raises(EnumerationError, match="at most 12 parts"):
        space_part(SPEC, 1, 13)
    with pytest.raises(EnumerationError, match="from 1 to 3"):
        space_part(SPEC, 4, 3)


def test_the_merged_top_is_the_whole_space_top(runs):
    whole, root, part_classes = runs
    merged = merge_parts(root)
    frame = whole.to_frame()
    want = frame[frame["certificate"] == "top"][["class_id", "objective_g"]]
    got = merged.frame[merged.frame["certificate"] == "top"][["class_id", "objective_g"]]
    assert list(got["class_id"]) == list(want["class_id"])
    assert got["objective_g"].tolist() == pytest.approx(want["objective_g"].tolist(), rel=1e-12)
    assert [r["objective_g"] for r in merged.summary["rows"]] == pytest.approx(want["objective_g"].tolist())
    # Classes that hold designs of two parts are one row: the parts' class counts add up to more.
    assert merged.summary["design_classes"] == whole.counts["design_classes"] < part_classes
    assert merged.summary["designs"] == whole.counts["designs"]
    assert merged.parts["complete"] and merged.parts["missing"] == []


def test_a_ranked_topology_gets_the_rank_of_the_whole_space(runs):
    whole, root, _ = runs
    entry = merge_parts(root).summary["ranked"][0]
    want = whole.ranked[0]
    assert (entry["rank"], entry["rank_certified"]) == (want["rank"], want["rank_certified"])
    assert entry["best_objective_g"] == pytest.approx(want["best_objective_g"])


def test_the_merged_folder_is_a_screening_folder_whose_certificate_rechecks(runs, tmp_path):
    _, root, _ = runs
    folder = tmp_path / "merged"
    shutil.copytree(root, folder)
    write_merged(merge_parts(folder), plots=False)
    cert = certificate(read_screen_folder(folder))
    assert cert["certified"] is True
    assert (folder / "report.html").is_file() and (folder / "top" / "screen-01.yaml").is_file()


def test_a_missing_part_is_named_and_the_certificate_covers_the_others_only(runs, tmp_path):
    _, root, _ = runs
    folder = tmp_path / "partial"
    shutil.copytree(root, folder)
    (folder / part_folder_name(2, 3) / "screen.json").unlink()
    assert finished_parts(folder, 3) == [1, 3]
    merged = merge_parts(folder)
    assert merged.parts["missing"] == [2] and merged.parts["unfinished"] == [2]
    assert not merged.parts["complete"]
    assert not merged.summary["ranked"][0]["rank_certified"]
    write_merged(merged, plots=False)
    cert = certificate(read_screen_folder(folder))
    assert cert["certified"] is None and "1 missing" in cert["why"]


def test_parts_of_other_runs_are_refused(runs, tmp_path):
    _, root, _ = runs
    folder = tmp_path / "mixed"
    shutil.copytree(root, folder)
    path = folder / part_folder_name(3, 3) / "screen.json"
    path.write_text(path.read_text().replace('"max_clutches": 2', '"max_clutches": 3'))
    with pytest.raises(InputFileError, match="differ in max_clutches"):
        merge_parts(folder)
    with pytest.raises(InputFileError, match="no part folders"):
        merge_parts(tmp_path)


def test_a_damaged_part_csv_is_one_error(runs, tmp_path):
    _, root, _ = runs
    folder = tmp_path / "damaged"
    shutil.copytree(root, folder)
    path = folder / part_folder_name(1, 3) / "screen.csv"
    lines = path.read_text().splitlines()
    lines[1] = "not-hex" + lines[1][lines[1].index(","):]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputFileError, match="class_id that is not the 16 hex digits"):
        merge_parts(folder)


def test_gzipped_part_csvs_merge_to_the_same_ranking(runs, tmp_path):
    """``gzip DIR/part-*/screen.csv`` saves disk (a 3-PG part: 410 MB -> 53 MB) and changes nothing merged."""
    _, root, _ = runs
    folder = tmp_path / "gzipped"
    shutil.copytree(root, folder)
    for i in (1, 3):
        path = folder / part_folder_name(i, 3) / "screen.csv"
        with path.open("rb") as src, gzip.open(path.with_suffix(".csv.gz"), "wb") as dst:
            shutil.copyfileobj(src, dst)
        path.unlink()
    plain, packed = merge_parts(root), merge_parts(folder)
    assert packed.parts["complete"] and finished_parts(folder, 3) == [1, 2, 3]
    assert finished_parts(folder, 4) == [] and finished_parts(tmp_path / "none", 3) == []
    pd.testing.assert_frame_equal(packed.frame, plain.frame)
    assert packed.summary["rows"] == plain.summary["rows"]
    # A truncated gzip file is one error naming the file, not a traceback.
    path = folder / part_folder_name(1, 3) / "screen.csv.gz"
    path.write_bytes(path.read_bytes()[:200])
    with pytest.raises(InputFileError, match="screen.csv.gz' is not a screening CSV"):
        merge_parts(folder)


def test_a_ranked_topology_whose_class_row_was_not_kept_is_still_placed():
    """A part holds the class, unevaluated and beyond the kept rows: ranked by its own total, with its interval.

    Seen on the 3-PG two-link space: 3PG-1's class was in parts 1 and 3, but the merge said it was in none.
    """
    import pandas as pd

    from hevpg_modes.io.outputs.merge import _placed

    rows = [{"design": d, "members": d, "rank": i + 1, "evaluated": True, "status": "ok", "objective_g": v,
             "lower_bound_g": v - 1.0} for i, (d, v) in enumerate([("a", 5.0), ("b", 8.0), ("c", 12.0)])]
    low = pd.DataFrame({"class_id": ["x", "y", "z"], "lower_bound_g": [9.0, 9.5, 11.0]})
    entry = {"name": "preset", "in_space": True, "design": "not-kept", "objective_g": 10.0, "status": "ok"}
    (placed,) = _placed([(1, dict(entry))], rows, low, complete=True)
    assert placed["in_space"] and "note" not in placed
    # two evaluated classes below 10 g, and two unevaluated ones whose bounds are below it
    assert (placed["rank"], placed["undetermined_classes"], placed["rank_upper"]) == (3, 2, 5)
    assert not placed["rank_certified"]
    (alone,) = _placed([(1, dict(entry))], rows, low.iloc[:0], complete=True)
    assert alone["rank"] == 3 and alone["rank_certified"]
    (short,) = _placed([(1, dict(entry, status="shortfall"))], rows, low, complete=True)
    assert short["in_space"] and short["rank"] is None and not short["rank_certified"]
    assert "neither evaluated nor among the kept rows" in short["note"]
    (outside,) = _placed([(1, dict(entry, in_space=False))], rows, low, complete=True)
    assert outside["rank"] is None and outside["note"] == "its class is in none of the parts merged"


@pytest.fixture(scope="module")
def prior_runs(tmp_path_factory, short_cycle):
    """The three parts run one after another, each pruning against the parts finished before it (as the CLI does)."""
    from hevpg_modes.design.objective import Objective
    from hevpg_modes.energy.dp.options import DPOptions
    from hevpg_modes.io.outputs.merge import finished_part_values

    root = tmp_path_factory.mktemp("prior")
    kw = dict(top=TOP, presets=False, mode_cache="off")
    alone, pruned, used_by = [], [], []
    for i in (1, 2, 3):
        part, n_layouts = space_part(SPEC, i, 3)
        info = {"index": i, "count": 3, "layouts": len(part.layouts), "layouts_of_space": n_layouts,
                "top": TOP, "top_per_group": 1, "space": repr(SPEC)}
        reference = {"part": info, "dp_options": DPOptions().to_dict(), "objective": Objective().to_dict(),
                     "cycles": [short_cycle.name]}
        prior, used, skipped = finished_part_values(root, i, 3, reference)
        assert skipped == []
        res = screen(part, [short_cycle], prior=prior, **kw)
        res.part = dict(info, prior_parts=used)
        write_screen(res, root / part_folder_name(i, 3), plots=False)
        pruned.append(res)
        used_by.append(used)
        alone.append(screen(part, [short_cycle], **kw))
    return root, alone, pruned, used_by


def test_parts_pruned_against_finished_parts_merge_to_the_whole_space_top(runs, prior_runs):
    whole = runs[0]
    root, alone, pruned, used_by = prior_runs
    assert used_by == [[], [1], [1, 2]]
    # Fewer DPs in all, none more in any part; the first part has no prior and runs as before.
    dps = [r.counts["dp_runs"] for r in pruned]
    assert dps[0] == alone[0].counts["dp_runs"]
    assert all(p <= a.counts["dp_runs"] for p, a in zip(dps, alone)) and sum(dps) < sum(
        a.counts["dp_runs"] for a in alone)
    merged = merge_parts(root)
    frame = whole.to_frame()
    want = frame[frame["certificate"] == "top"]
    got = merged.frame[merged.frame["certificate"] == "top"]
    assert list(got["class_id"]) == list(want["class_id"])
    assert got["objective_g"].tolist() == pytest.approx(want["objective_g"].tolist(), rel=1e-12)
    write_merged(merged, plots=False)
    assert certificate(read_screen_folder(root))["certified"] is True


def test_a_pruned_part_certifies_only_rows_no_unevaluated_class_can_beat(prior_runs):
    for res in prior_runs[2]:
        frame = res.to_frame()
        ok = frame[frame["status"] == "ok"]
        unevaluated = ok.loc[~ok["evaluated"], "lower_bound_g"]
        floor = unevaluated.min() if len(unevaluated) else float("inf")
        certified = ok[ok["certificate"] == "top"]
        assert (certified["objective_g"] <= floor).all()
        assert certified["evaluated"].all()


def test_a_row_above_an_unevaluated_bound_is_not_certified():
    from hevpg_modes.design.screening.result import mark_certificates

    def row(value, evaluated, lb, clutches=2):
        return {"status": "ok", "evaluated": evaluated, "objective_g": value if evaluated else None,
                "lower_bound_g": lb, "n_clutches": clutches}

    rows = [row(10.0, True, 9.0), row(11.0, True, 10.0), row(12.0, True, 11.0), row(None, False, 11.5),
            row(13.0, True, 12.5, clutches=3)]
    mark_certificates(rows, top=3, top_per_group=1)
    # The 12 g row comes after an unevaluated class whose bound (11.5 g) is below it: its rank is not exact.
    assert [r["certificate"] for r in rows] == ["top", "top", None, None, "clutches"]
    mark_certificates(rows, top=3, top_per_group=1, floors=(11.9, {2: 11.9}))
    assert rows[2]["certificate"] is None
    mark_certificates(rows, top=3, top_per_group=1, floors=(12.0, {2: 12.0}))
    assert rows[2]["certificate"] == "top"
