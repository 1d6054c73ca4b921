"""Every CSV the library writes reads with a plain ``pandas.read_csv(path)``: its header is the first line.

The commands of ``tests/io/conftest.py::COMMAND_RUNS`` (every one with ``--out``: enumerate, maps, dp, nlp,
compare, simulate, simulate --all, screen, sizing, performance; modes and cycles write no file) and the
component-map exports run once with the smallest inputs; each ``*.csv`` they leave is read here.
"""

import math

import pandas as pd
import pytest

from hevpg_modes.simulation.policy import load_policy_frame

#: Runs that must leave at least one CSV (the others write JSON, YAML or PNG only).
WRITES_CSV = {"enumerate", "dp", "nlp", "compare", "simulate", "simulate_rule", "simulate_all", "screen", "sizing",
              "performance", "component_maps"}


def _csv_files(command_outputs):
    return sorted(path for _, out in command_outputs.values() for path in out.rglob("*.csv"))


def test_every_csv_writing_command_left_csvs(command_outputs):
    for run in WRITES_CSV:
        assert list(command_outputs[run][1].rglob("*.csv")), f"{run} wrote no CSV"


def test_every_csv_reads_with_plain_read_csv(command_outputs):
    files = _csv_files(command_outputs)
    assert len(files) >= 12
    for path in files:
        first_line = path.read_text(encoding="utf-8").split("\n", 1)[0]
        assert not first_line.startswith("#"), f"{path.name} starts with a comment line"
        frame = pd.read_csv(path)
        assert len(frame.columns) > 1 and len(frame) >= 1, path.name
        assert not any(str(c).startswith("#") or str(c).startswith("Unnamed") for c in frame.columns), \
            f"{path.name}: header not on the first line: {list(frame.columns)[:4]}"
        assert ",".join(map(str, frame.columns)) == first_line.strip(), path.name
        first_row = frame.iloc[0].tolist()
        assert not all(isinstance(v, float) and math.isnan(v) for v in first_row), f"{path.name}: an empty first row"


def test_the_policy_csv_reads_back_with_its_sidecar(command_outputs, recwarn):
    """dp --out writes the policy without a comment line; simulate finds the provenance in the JSON beside it."""
    policies = [p for run in ("dp", "simulate") for p in command_outputs[run][1].glob("*.csv")
                if p.name.startswith("dp_") or p.name.endswith("_policy.csv")]
    assert len(policies) == 2
    for path in policies:
        frame = load_policy_frame(path)
        assert frame.attrs["hevpg_policy"]["topology"] == "1PG-1", path.name
        pd.testing.assert_frame_equal(pd.read_csv(path)[["time_s"]], frame[["time_s"]])
    assert not [w for w in recwarn if "provenance" in str(w.message)]


@pytest.mark.parametrize("text", ["# a comment\nx,y\n1,2\n", "\nx,y\n1,2\n"])
def test_the_header_check_sees_a_comment_line(tmp_path, text):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    frame = pd.read_csv(path)
    first_line = text.split("\n", 1)[0]
    assert first_line.startswith("#") or ",".join(map(str, frame.columns)) != first_line.strip()


def test_a_large_screen_csv_reads_without_a_mixed_types_warning(tmp_path):
    """screen.csv's certificate column is a word on every row: a few certified rows among many do not make
    pandas guess two types for it (which an empty cell on the other rows would, chunk by chunk)."""
    import warnings

    from hevpg_modes.design.screening.result import NO_CERTIFICATE, csv_certificates

    n = 300_000
    values = [None] * n
    values[:5] = ["top"] * 5
    values[7] = "clutches"
    path = tmp_path / "screen.csv"
    pd.DataFrame({"rank": range(1, n + 1), "certificate": csv_certificates(values)}).to_csv(path, index=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        frame = pd.read_csv(path)
    assert list(frame["certificate"][:8]) == ["top"] * 5 + [NO_CERTIFICATE, NO_CERTIFICATE, "clutches"]
    assert (frame["certificate"][8:] == NO_CERTIFICATE).all()
    # the empty cells this replaces do make pandas warn (the test above would fail with them)
    pd.DataFrame({"rank": range(1, n + 1), "certificate": values}).to_csv(path, index=False)
    with pytest.warns(pd.errors.DtypeWarning):
        pd.read_csv(path)
