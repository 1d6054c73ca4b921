"""The JSON outputs against their published schemas (hevpg_modes.io.schemas, data/schemas/, docs/json_schemas.md).

Every ``--json`` object and every JSON file of the runs in ``tests/io/conftest.py::COMMAND_RUNS``
is validated with ``jsonschema`` (a test dependency only) against the schema of its output; the
published schema files and the docs page are the ones generated from the one Python description.
"""

import fnmatch
import inspect
import json
import re
from pathlib import Path

import jsonschema
import pytest
from command_runs import COMMAND_RUNS

from hevpg_modes.base.data_files import data_path
from hevpg_modes.cli import main, performance_cmd, screen_cmd
from hevpg_modes.cli.cycles_cmd import TABLE_COLUMNS as CYCLES_TABLE_COLUMNS
from hevpg_modes.cli.dp_cmd import _JSON_KEYS as DP_TABLE_KEYS
from hevpg_modes.cli.dp_cmd import _TRANSITION_KEYS as DP_TRANSITION_KEYS
from hevpg_modes.cli.modes_cmd import TABLE_COLUMNS as MODES_TABLE_COLUMNS
from hevpg_modes.cli.simulate_cmd import JSON_KEYS as SIMULATE_TABLE_KEYS
from hevpg_modes.design.performance.metrics import performance_figures
from hevpg_modes.io.schemas import SCHEMA_VERSION_KEY, SCHEMAS, json_schema, schema_file_text, schemas_markdown
from hevpg_modes.layouts.enumeration import make_spec, run_enumeration

ROOT = Path(__file__).resolve().parents[2]
#: The schema of each JSON file a command writes, by its name (the first matching pattern wins).
FILE_SCHEMAS = [("sim_*_policy.json", "policy"), ("sim_*.json", "simulate"), ("dp_*.json", "dp"),
                ("nlp_*.json", "nlp"), ("compare_*.json", "compare"), ("performance_*.json", "performance"),
                ("screen.json", "screen"), ("sizing.json", "sizing"), ("*_map.json", "component_map"),
                ("*_max_torque.json", "component_map")]


def _validate(name, obj, where):
    errors = sorted(jsonschema.Draft202012Validator(json_schema(name)).iter_errors(obj), key=str)
    assert not errors, f"{where} against schema {name}: " + "; ".join(
        f"{'/'.join(map(str, e.absolute_path))}: {e.message}" for e in errors[:5])


def test_every_schema_is_a_valid_draft_2020_12_schema():
    for name in SCHEMAS:
        jsonschema.Draft202012Validator.check_schema(json_schema(name))


@pytest.mark.parametrize("run", list(COMMAND_RUNS))
def test_the_printed_json_follows_its_schema(command_outputs, run):
    printed, _ = command_outputs[run]
    schema = COMMAND_RUNS[run][0]
    assert next(iter(printed)) == SCHEMA_VERSION_KEY and printed[SCHEMA_VERSION_KEY] == SCHEMAS[schema].version
    _validate(schema, printed, f"hevpg {' '.join(COMMAND_RUNS[run][1][:2])} --json")


def test_every_written_json_file_follows_its_schema(command_outputs):
    files = sorted(p for _, out in command_outputs.values() for p in out.rglob("*.json"))
    assert len(files) >= 10
    for path in files:
        schema = next((s for pattern, s in FILE_SCHEMAS if fnmatch.fnmatch(path.name, pattern)), None)
        assert schema is not None, f"{path.name}: a JSON file of no known schema"
        data = json.loads(path.read_text())
        assert data[SCHEMA_VERSION_KEY] == SCHEMAS[schema].version, path.name
        _validate(schema, data, path.name)


def test_a_schema_refuses_what_it_does_not_describe(command_outputs):
    printed, _ = command_outputs["modes"]
    with pytest.raises(AssertionError, match="schema_version"):
        _validate("modes", {k: v for k, v in printed.items() if k != SCHEMA_VERSION_KEY}, "no version")
    with pytest.raises(AssertionError, match="dof"):
        _validate("modes", {**printed, "states": [{**printed["states"][0], "dof": "one"}]}, "a string dof")
    with pytest.raises(AssertionError, match="Additional properties"):
        _validate("modes", {**printed, "extra": 1}, "an unknown key of a closed schema")


def test_the_published_schema_files_are_the_generated_ones():
    folder = Path(data_path("schemas"))
    assert sorted(p.name for p in folder.glob("*.schema.json")) == sorted(f"{n}.schema.json" for n in SCHEMAS)
    for name in SCHEMAS:
        assert (folder / f"{name}.schema.json").read_text() == schema_file_text(name), (
            f"data/schemas/{name}.schema.json is stale: python -c 'from hevpg_modes.io.schemas import "
            "write_schema_files; write_schema_files(\"data/schemas\")'")


def test_the_docs_page_holds_the_generated_reference():
    page = (ROOT / "docs" / "json_schemas.md").read_text()
    assert schemas_markdown() in page, ("docs/json_schemas.md is stale: paste schemas_markdown() below its "
                                        "'## Reference' heading")
    for name, schema in SCHEMAS.items():
        assert re.search(rf"`{name}` \(version {schema.version}\)", page)


# --json carries what the table shows, each command's table columns from the code that prints them


def test_modes_json_has_every_table_column(command_outputs, capsys):
    assert main(["modes", "1PG-1"]) == 0
    header = capsys.readouterr().out.splitlines()[1]
    for column in MODES_TABLE_COLUMNS:  # the printed header is the list the test reads
        assert column in header
    for state in command_outputs["modes"][0]["states"]:
        for column, keys in MODES_TABLE_COLUMNS.items():
            assert set(keys) <= set(state), f"table column {column!r} has no JSON key"


def test_enumerate_json_has_every_table_column(command_outputs):
    result = run_enumeration(make_spec(1, mg2_on_output=True), keep_rows=False)
    table = result.mode_table()
    for row in command_outputs["enumerate_table"][0]["layouts"]:
        assert list(row) == list(table.columns)
    summary = command_outputs["enumerate"][0]
    assert summary["layouts_by_type"] == dict(result.by_type_layouts())  # the 'layouts reaching it' column
    assert set(result.summary()) < set(summary)


def test_dp_and_simulate_json_have_every_table_key(command_outputs):
    dp = command_outputs["dp"][0]
    assert set(DP_TABLE_KEYS) | set(DP_TRANSITION_KEYS) | {"time_per_mode_type_s", "energy_kj", "infeasible"} <= set(dp)
    for run in ("simulate", "simulate_rule"):
        assert set(SIMULATE_TABLE_KEYS) | {"energy_kj"} <= set(command_outputs[run][0])


def _keys_read(function, name):
    """The keys ``name[...]`` and ``name.get(...)`` that ``function``'s source reads: the table's columns."""
    source = inspect.getsource(function)
    return {a or b for a, b in re.findall(rf"\b{name}\[[\"'](\w+)[\"']\]|\b{name}\.get\([\"'](\w+)", source)}


def test_the_key_reader_sees_the_table_code():
    assert {"total_fuel_g", "saving_vs_presets_pct", "tie_with_previous"} <= _keys_read(screen_cmd._print_table, "r")


def test_screen_and_sizing_json_have_every_table_column(command_outputs):
    screen = command_outputs["screen"][0]
    # n_members is the length of members, which the JSON lists
    row_keys = _keys_read(screen_cmd._print_table, "r") - {"n_members"} | {"members"}
    for row in screen["rows"]:
        assert row_keys <= set(row), sorted(row_keys - set(row))
    preset_keys = _keys_read(screen_cmd._print_table, "p") - {"note"}  # note: printed only when present
    assert screen["presets"] and all(preset_keys <= set(p) for p in screen["presets"])
    assert "fewer" in screen  # the 'best with n-1 PG(s)' line
    for row in command_outputs["sizing"][0]["rows"]:
        assert _keys_read(screen_cmd._print_sizing, "r") <= set(row)


def test_performance_json_has_every_figure_the_table_shows(command_outputs):
    shown = set(re.findall(r"figures\.(\w+)", inspect.getsource(performance_cmd._print_table)))
    assert len(shown) > 10 and shown <= set(command_outputs["performance"][0])
    figures = performance_figures("1PG-1", follow_cycles=())
    assert set(figures.to_dict()) <= set(command_outputs["performance"][0])


def test_cycles_json_has_every_table_column(command_outputs):
    for row in command_outputs["cycles"][0]["cycles"]:
        assert set(CYCLES_TABLE_COLUMNS.values()) <= set(row)


def test_every_command_that_prints_json_has_a_schema_run():
    from hevpg_modes.cli import SUBCOMMAND_MODULES

    run_commands = {argv[0] for _, argv in COMMAND_RUNS.values()}
    commands = {name.replace("_", "-") for name in SUBCOMMAND_MODULES}  # merge_parts_cmd is hevpg merge-parts
    assert commands <= run_commands, f"no schema run for: {sorted(commands - run_commands)}"
