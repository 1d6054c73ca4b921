"""``hevpg screen --part I/N`` and ``hevpg merge-parts DIR``: the parts, their merge, and one-line errors."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from hevpg_modes.cli import main

SCREEN = ["screen", "--pgs", "1", "--mg2-on-output", "--top", "3", "--no-progress", "--mode-cache", "off"]


@pytest.mark.parametrize("part, match", [
    ("3", "--part must be I/N"), ("a/b", "--part must be I/N"), ("0/3", "I must be from 1 to N"),
    ("4/3", "I must be from 1 to N"), ("1/99", "the space has 6 layouts, so at most 6 parts"),
])
def test_a_bad_part_is_one_line(part, match, tmp_path, capsys):
    assert main(SCREEN + ["--part", part, "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and len(err.splitlines()) == 1


def test_a_part_needs_an_output_folder(capsys):
    assert main(SCREEN + ["--part", "1/2"]) == 2
    assert "--part needs --out DIR" in capsys.readouterr().err


def test_parts_then_merge_print_the_whole_ranking(short_csv, tmp_path, capsys):
    out = tmp_path / "run"
    whole = tmp_path / "whole"
    assert main(SCREEN + ["--cycle", str(short_csv), "--out", str(whole)]) == 0
    capsys.readouterr()
    errs = []
    for i in (1, 2):
        assert main(SCREEN + ["--cycle", str(short_csv), "--part", f"{i}/2", "--out", str(out)]) == 0
        errs.append(capsys.readouterr().err)
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["part-1-of-2", "part-2-of-2"]
    # Each part says how many have finished and, at its own pace, how long the rest take.
    assert f"1 of 2 parts finished in {out}; at this part's " in errs[0] and "the 1 left take about" in errs[0]
    assert f"2 of 2 parts finished in {out}: hevpg merge-parts {out} ranks the whole space" in errs[1]
    # Part 2 pruned against part 1's results too, and said so.
    assert "prior: the top rows of 1 finished part(s) of this run prune this part too" in errs[1]
    summary = json.loads((out / "part-2-of-2" / "screen.json").read_text())
    assert summary["part"]["prior_parts"] == [1] and all("class_id" in r for r in summary["rows"])
    assert main(["merge-parts", str(out), "--no-plots"]) == 0
    printed = capsys.readouterr()
    text = printed.out
    assert "merge: part 2 of 2 read" in printed.err  # progress on stderr, the table on stdout
    assert "2 parts: 2 merged" in text and "certified: yes" in text
    assert "to finish" not in text
    merged, alone = pd.read_csv(out / "screen.csv"), pd.read_csv(whole / "screen.csv")
    top = alone[alone["certificate"] == "top"]
    assert list(merged[merged["certificate"] == "top"]["class_id"]) == list(top["class_id"])
    (out / "part-2-of-2" / "screen.json").unlink()  # as if part 2 had not finished
    assert main(["merge-parts", str(out), "--no-plots"]) == 0
    text = capsys.readouterr().out
    assert "2 parts: 1 merged, missing 2 (unfinished: 2)" in text and "--part I/2" in text
    assert "certified: not for the whole space" in text


def test_a_part_of_another_run_is_not_used_for_pruning(short_csv, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(SCREEN + ["--cycle", str(short_csv), "--part", "1/2", "--out", str(out)]) == 0
    capsys.readouterr()
    other = [a if a != "3" else "2" for a in SCREEN]  # --top 2: another run
    assert main(other + ["--cycle", str(short_csv), "--part", "2/2", "--out", str(out)]) == 0
    assert "prior: part 1: another run (part.top differ): not used" in capsys.readouterr().err
    assert json.loads((out / "part-2-of-2" / "screen.json").read_text())["part"]["prior_parts"] == []


def test_merge_parts_errors_are_one_line(tmp_path, capsys):
    assert main(["merge-parts", str(tmp_path / "none")]) == 2
    assert "no folder" in capsys.readouterr().err
    assert main(["merge-parts", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "no part folders" in err and len(err.splitlines()) == 1
    (tmp_path / "part-1-of-2").mkdir()
    assert main(["merge-parts", str(tmp_path)]) == 2
    assert "no part has finished yet" in capsys.readouterr().err
    assert main(["merge-parts", str(tmp_path), "--keep", "0"]) == 2
    assert "--keep" in capsys.readouterr().err


def test_a_part_of_a_sizing_run_is_refused(tmp_path, capsys):
    assert main(SCREEN + ["--part", "1/2", "--mg2-scale", "1,1.5", "--out", str(tmp_path / "run")]) == 2
    assert "--part splits a plain screening" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()  # refused before any folder is made
