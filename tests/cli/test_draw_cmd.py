"""``hevpg draw`` (and the diagrams of ``hevpg modes``, ``dp`` and ``compare`` in ``--out``): files, JSON, errors."""

from __future__ import annotations

import json

import pytest

from hevpg_modes.cli import main
from hevpg_modes.cli.draw_cmd import MAX_DIAGRAMS, write_diagrams
from hevpg_modes.gears.topology import load_topology


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_the_files_are_written_and_listed_in_a_table(tmp_path, capsys):
    code, out, err = run(capsys, "draw", "THS2-ZVW30", "--state", "B0", "--out", str(tmp_path))
    assert code == 0
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == ["lever_THS2-ZVW30_B0.png", "lever_THS2-ZVW30_B0.svg"]
    assert all(name in out for name in files) and out.splitlines()[1].split() == ["state", "file"]
    assert err.count("wrote ") == 2  # progress on stderr, the table on stdout


def test_json_is_the_topology_the_state_and_the_files(tmp_path, capsys):
    code, out, _ = run(capsys, "draw", "--topology", "2PG-1", "--state", "CL3+CL1", "--out", str(tmp_path), "--json")
    assert code == 0
    data = json.loads(out)
    assert data["topology"] == "2PG-1" and data["state"] == "CL1+CL3"
    assert [p.rsplit("/", 1)[-1] for p in data["files"]] == ["lever_2PG-1_CL1+CL3.svg", "lever_2PG-1_CL1+CL3.png"]
    assert all((tmp_path / p.rsplit("/", 1)[-1]).is_file() for p in data["files"])


def test_the_default_folder_is_the_current_one_and_a_file_is_a_topology(tmp_path, capsys, monkeypatch):
    source = tmp_path / "mine.yaml"
    source.write_text(load_topology("1PG-1").with_clutches({}, name="mine").to_yaml(), encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    code, out, _ = run(capsys, "draw", str(source), "--json")
    assert code == 0 and json.loads(out)["state"] == "none"
    assert (tmp_path / "lever_mine.svg").is_file() and (tmp_path / "lever_mine.png").is_file()


def test_state_all_draws_every_clutch_state(tmp_path, capsys):
    code, out, _ = run(capsys, "draw", "2PG-1", "--state", "all", "--out", str(tmp_path), "--json")
    assert code == 0
    data = json.loads(out)
    assert data["state"] == "all" and len(data["files"]) == 2 * 2**3 == len(list(tmp_path.iterdir()))
    assert (tmp_path / "lever_2PG-1.svg").is_file() and (tmp_path / "lever_2PG-1_CL1+CL2+CL3.png").is_file()


@pytest.mark.parametrize("argv, words", [
    (["2PG-1", "--state", "CL1+CL9"], ["CL9", "CL1", "CL2", "CL3"]),
    (["no/such/topology.yaml"], ["TOPOLOGY"]),
    (["2PG-1", "--topology", "1PG-1"], ["two topologies"]),
    ([], ["give a topology"]),
])
def test_bad_input_is_one_line_without_a_traceback(argv, words, tmp_path, capsys):
    code, out, err = run(capsys, "draw", *argv, "--out", str(tmp_path))
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err and err.startswith("hevpg draw: error:")
    assert all(word in err for word in words), err
    assert not list(tmp_path.iterdir())  # nothing written


def test_too_many_states_are_refused_before_any_drawing(tmp_path, capsys):
    clutches = {f"B{i}": ["PG1.S" if i % 2 else "PG1.R", "ground"] for i in range(2)}
    clutches.update({f"C{i}": [a, b] for i, (a, b) in enumerate([("PG1.S", "PG1.R"), ("PG1.S", "PG1.C"),
                                                                  ("PG1.R", "PG1.C"), ("PG1.S", "OUT"),
                                                                  ("PG1.R", "OUT")])})
    source = tmp_path / "seven.yaml"
    source.write_text(load_topology("1PG-1").with_clutches(clutches, name="seven").to_yaml(), encoding="utf-8")
    assert 2 ** len(clutches) > MAX_DIAGRAMS
    code, _, err = run(capsys, "draw", str(source), "--state", "all", "--out", str(tmp_path / "out"))
    assert code == 2 and "--state all would write 128 diagrams" in err and not (tmp_path / "out").exists()


def test_write_diagrams_without_a_folder_writes_nothing(tmp_path):
    assert write_diagrams(None, ["1PG-1"]) == []
    assert [p.name for p in write_diagrams(tmp_path, ["1PG-1"], ["CL1"])] == ["lever_1PG-1_CL1.svg",
                                                                               "lever_1PG-1_CL1.png"]


def test_modes_out_writes_one_diagram_per_listed_clutch_state(tmp_path, capsys):
    code, out, _ = run(capsys, "modes", "2PG-2", "--out", str(tmp_path), "--json")
    assert code == 0
    states = ["+".join(s["clutches"]) for s in json.loads(out)["states"]]
    expected = {f"lever_2PG-2{'_' + s if s else ''}.{ext}" for s in states for ext in ("svg", "png")}
    assert {p.name for p in tmp_path.iterdir()} == expected and len(expected) == 2 * 2**3
    code, _, err = run(capsys, "modes", "--list", "--out", str(tmp_path))
    assert code == 2 and "drop --list or --out" in err


def test_dp_and_compare_out_hold_the_diagrams_of_their_topologies(tmp_path, capsys, short_csv):
    code, _, _ = run(capsys, "dp", "1PG-1", "--cycle", str(short_csv), "--out", str(tmp_path / "dp"), "--json")
    assert code == 0 and (tmp_path / "dp" / "lever_1PG-1.svg").is_file() and (tmp_path / "dp" / "lever_1PG-1.png").is_file()
    code, _, _ = run(capsys, "compare", "--topologies", "1PG-1", "2PG-2", "--cycle", str(short_csv), "--no-sim",
                     "--workers", "1", "--out", str(tmp_path / "compare"), "--json")
    assert code == 0
    assert {p.name for p in (tmp_path / "compare").glob("lever_*")} == {
        "lever_1PG-1.svg", "lever_1PG-1.png", "lever_2PG-2.svg", "lever_2PG-2.png"}
