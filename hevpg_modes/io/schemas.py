"""The versioned schemas of every JSON the ``hevpg`` commands print (``--json``) or write (``--out``).

One Python description per schema (:data:`SCHEMAS`: its name, version, the
outputs it covers and its fields with types and units) is the only
definition.  Everything else is derived from it:

* :func:`stamped` puts ``"schema_version"`` first in an output object;
* :func:`json_schema` is the JSON Schema (draft 2020-12) of one schema, published
  as ``data/schemas/<name>.schema.json`` (:func:`write_schema_files`);
* :func:`schemas_markdown` is the reference part of ``docs/json_schemas.md``.

A schema is *closed* (``additionalProperties: false``) where the shape is
stable, and *open* where an object carries keys that depend on the options or
on the cycles of the run (the DP totals, a screening row, the per-cycle maps);
an open object still lists its known keys with their types.  A version is
raised when a key is removed or renamed or its meaning or unit changes;
adding a key to an open object keeps the version.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hevpg_modes.base.run_control import write_text_atomic

__all__ = ["Field", "Shape", "Schema", "SCHEMAS", "SCHEMA_VERSION_KEY", "stamped", "json_schema",
           "schemas_markdown", "schema_file_text", "write_schema_files"]

#: The key every output object carries first: the version of its schema (an integer).
SCHEMA_VERSION_KEY = "schema_version"
#: The JSON Schema dialect of the published files.
DIALECT = "https://json-schema.org/draft/2020-12/schema"
_TYPES = {"str": "string", "int": "integer", "num": "number", "bool": "boolean", "obj": "object",
          "arr": "array", "null": "null"}


@dataclass(frozen=True)
class Shape:
    """The keys of one JSON object.

    Parameters
    ----------
    fields : tuple of Field
        Its known keys.
    open : bool
        Other keys allowed (``additionalProperties``).
    values : str, optional
        For a map with free keys (a cycle name, a mode type): the type of every value (``"num"``).
    """

    fields: tuple[Field, ...] = ()
    open: bool = False
    values: str | None = None


@dataclass(frozen=True)
class Field:
    """One key of an output object.

    Parameters
    ----------
    name : str
    types : str
        ``|``-separated short types: ``str``, ``int``, ``num``, ``bool``, ``obj``, ``arr``, ``null``.
    text : str
        What it is.
    unit : str
        Its unit ("" for none).
    required : bool
        Always present.
    items : str or Shape, optional
        An array's items: a short type, or the shape of its objects.
    shape : Shape, optional
        An object's keys.
    """

    name: str
    types: str
    text: str
    unit: str = ""
    required: bool = True
    items: str | Shape | None = None
    shape: Shape | None = None


@dataclass(frozen=True)
class Schema:
    """One versioned output schema.

    Parameters
    ----------
    name : str
        File stem of ``data/schemas/<name>.schema.json``.
    version : int
        The ``schema_version`` its outputs carry.
    title : str
    outputs : tuple of str
        The commands and files that carry it.
    shape : Shape
        The keys of the top-level object (``schema_version`` is added).
    """

    name: str
    version: int
    title: str
    outputs: tuple[str, ...]
    shape: Shape


def _f(name: str, types: str, text: str, unit: str = "", required: bool = True, items: str | Shape | None = None,
       shape: Shape | None = None) -> Field:
    return Field(name, types, text, unit, required, items, shape)


def _opt(name: str, types: str, text: str, unit: str = "", items: str | Shape | None = None,
         shape: Shape | None = None) -> Field:
    return Field(name, types, text, unit, False, items, shape)


_NUM_MAP = Shape(values="num")
_ENERGY = Shape((), open=True, values="num|null")
_TOPOLOGY = Shape(open=True, fields=(_f("name", "str", "topology name"),))
_DP_CORE = (
    _f("topology", "str", "topology name"),
    _f("cycle", "str", "cycle name"),
    _f("soc_final_mode", "str", "final-SoC condition: sustain, free, target"),
    _f("grid", "str", "control grid name"),
    _f("engine_fuel_g", "num|null", "fuel burnt by the engine", "g"),
    _f("equivalent_fuel_g", "num|null", "fuel equivalent of the battery's net energy", "g"),
    _f("total_fuel_g", "num|null", "engine fuel plus equivalent fuel", "g"),
    _f("fuel_l_100km", "num|null", "total fuel per distance", "L/100 km"),
    _f("distance_km", "num", "cycle distance", "km"),
    _f("soc_initial", "num", "initial state of charge", "-"),
    _f("soc_final", "num|null", "final state of charge", "-"),
    _f("objective", "num|null", "the minimised cost", "g"),
    _f("mode_shifts", "int", "changes of operating mode"),
    _f("clutch_shifts", "int", "changes of clutch state"),
    _f("engine_starts", "int", "engine starts"),
    _f("time_per_mode_type_s", "obj", "time in each mode type (key: the type number)", "s", shape=_NUM_MAP),
    _f("time_per_clutch_state_s", "obj", "time in each clutch state (key: its label)", "s", shape=_NUM_MAP),
    _f("infeasible_steps", "int", "steps whose demand no mode meets"),
    _f("shortfall_steps", "int", "steps delivered short"),
    _f("max_shortfall_nm", "num", "largest wheel-torque shortfall", "N·m"),
    _f("missed_wheel_energy_kj", "num", "wheel energy demanded but not delivered", "kJ"),
    _f("wheel_energy_kj", "num", "wheel energy demanded", "kJ"),
    _f("infeasible", "arr", "the short steps: time_s [s], shortfall_nm [N·m], reason", items=Shape(open=True)),
    _f("energy_kj", "obj", "energy audit: where the fuel energy went (key: the term)", "kJ", shape=_ENERGY),
    _opt("energy_closure", "num|null", "relative closure error of the energy audit", "-"),
    _opt("transition_costs", "str", "transition-cost model: physical or off"),
    _opt("transition_cost_g", "num", "fuel charged for mode changes", "g"),
    _opt("lower_bound", "num|null", "certified lower bound of the objective", "g"),
    _opt("optimality_gap_pct", "num|null", "objective above the lower bound", "%"),
    _opt("runtime_s", "num", "wall time of the run", "s"),
    _opt("notes", "obj", "explanations of unusual results (key: topic)", shape=Shape(values="str")),
)
_DP_SHAPE = Shape(_DP_CORE, open=True)
_POLICY_PROVENANCE = Shape((
    _f("topology", "str", "topology the policy was computed for"),
    _opt("topology_sha256", "str", "first 16 hex digits of the SHA-256 of its definition, name left out"),
    _f("clutch_states", "arr", "its useful clutch states", items="str"),
    _f("cycle", "str", "cycle name"),
    _f("cycle_duration_s", "num", "rows times step", "s"),
    _f("dt_s", "num", "time step of the rows", "s"),
))
_MODE_STATE = Shape((
    _f("clutches", "arr", "engaged clutches (table: clutches)", items="str"),
    _f("dof", "int", "degrees of freedom (table: dof)"),
    _f("status", "str", "useful, infeasible or redundant (table: status)"),
    _f("mode_type", "int|null", "mode type 1-14, null when not useful (table: type)"),
    _f("mode_name", "str|null", "name of the mode type (table: mode type)"),
    _f("engine_off_type", "int|null", "mode type with the engine unfuelled (table: engine off)"),
    _f("free_speeds", "arr", "components whose speed is free (table: controls)", items="str"),
    _f("free_torques", "arr", "components whose torque is free (table: controls)", items="str"),
    _f("reason", "str|null", "why the state is not useful (table: reason)"),
))
_SIM_SHAPE = Shape(open=True, fields=(
    _f("topology", "str", "topology name"),
    _f("cycle", "str", "cycle name"),
    _f("policy", "str", "supervisor: table, feedback or rule"),
    _f("dt_s", "num", "simulation step", "s"),
    _f("speed_rms_kmh", "num", "RMS speed-tracking error", "km/h"),
    _f("speed_max_error_kmh", "num", "largest speed-tracking error", "km/h"),
    _f("speed_rms_followable_kmh", "num|null", "RMS error where the demand can be followed", "km/h"),
    _f("speed_max_error_followable_kmh", "num|null", "largest error where the demand can be followed", "km/h"),
    _f("followable_fraction", "num", "share of the time the demand can be followed", "-"),
    _f("shortfall_s", "num", "time delivered short", "s"),
    _f("torque_tracking_rms_nm", "num", "RMS wheel-torque tracking error", "N·m"),
    _f("torque_vs_policy_rms_nm", "num|null", "RMS wheel torque against the policy's", "N·m"),
    _f("engine_fuel_g", "num", "fuel burnt by the engine", "g"),
    _f("equivalent_fuel_g", "num", "fuel equivalent of the battery's net energy", "g"),
    _f("total_fuel_g", "num", "engine fuel plus equivalent fuel", "g"),
    _f("soc_final", "num", "final state of charge", "-"),
    _f("clutch_events", "int", "clutch engagements and releases"),
    _f("aborted_synchronisations", "int", "clutch synchronisations given up"),
    _f("mode_changes", "int", "changes of operating mode"),
    _f("engine_starts", "int", "engine starts"),
    _f("max_clutch_speed_jump_rad_s", "num", "largest slip speed at an engagement", "rad/s"),
    _f("max_vehicle_speed_jump_kmh", "num", "largest vehicle-speed step", "km/h"),
    _f("wheel_energy_demanded_kj", "num", "wheel energy demanded", "kJ"),
    _f("wheel_energy_missed_kj", "num", "wheel energy not delivered", "kJ"),
    _f("energy_balance_closure", "num|null", "relative closure of the gearbox energy balance", "-"),
    _f("runtime_s", "num", "wall time", "s"),
    _f("energy_kj", "obj", "energy audit (key: the term)", "kJ", shape=_ENERGY),
    _opt("dp_total_fuel_g", "num|null", "the DP's total fuel for the same cycle", "g"),
    _opt("dp_soc_final", "num|null", "the DP's final state of charge", "-"),
    _opt("fuel_vs_dp_percent", "num|null", "simulated total fuel above the DP's", "%"),
    _opt("energy", "obj", "energy flows of the run (files only)", "kJ", shape=Shape(open=True)),
    _opt("notes", "obj", "explanations of unusual results (key: topic)", shape=Shape(values="str")),
))
_SCREEN_ROW = Shape(open=True, fields=(
    _f("rank", "int", "rank by the objective (ties share a rank)"),
    _f("design", "str", "representative design: layout | clutches"),
    _opt("class_id", "str", "the design class (16 hex digits of its operating modes; the CSV's class_id)"),
    _f("members", "arr", "designs of the class (table: members)", items="str"),
    _f("n_pgs_effective", "int", "gears carrying torque (table: PGs)"),
    _f("idle_gears", "int", "gears carrying no torque"),
    _f("n_clutches", "int", "clutches (table: cl)"),
    _f("status", "str", "ok, shortfall or infeasible"),
    _f("total_fuel_g", "num|null", "total fuel over the cycles (table: fuel g)", "g"),
    _f("objective_g", "num|null", "the ranked value", "g"),
    _f("fuel_g_by_cycle", "obj", "total fuel per cycle (key: cycle name)", "g", shape=Shape(values="num|null")),
    _f("shortfall_s", "num", "time delivered short (table: short s)", "s"),
    _f("missed_wheel_energy_kj", "num", "wheel energy not delivered", "kJ"),
    _f("gap_pct", "num|null", "objective above the class's lower bound (table: gap %)", "%"),
    _f("topology", "obj", "the design as a topology", shape=_TOPOLOGY),
    _opt("saving_vs_presets_pct", "num|null", "saving against the best preset (table: vs pre%)", "%"),
    _opt("saving_vs_fewer_pct", "num|null", "saving against one gear fewer (table: vs n-1%)", "%"),
    _opt("mode_types", "arr", "mode types used (table: types)", items="int|str"),
    _opt("tie_with_previous", "bool", "same objective as the row above (table: '=')"),
    _opt("certificate", "str", "what certifies the row: top (the overall top k), clutches (best of its clutch "
         "count, --top-per-group) or none"),
    _opt("clutch_rank", "int|null", "rank among the designs with as many clutches"),
))
_SCREEN_COMMON = (
    _f("pgs", "int", "planetary gears of the space"),
    _f("max_clutches", "int|null", "largest number of clutches"),
    _f("cycles", "arr", "cycle names", items="str"),
    _f("designs", "int", "designs of the space"),
    _f("design_classes", "int", "classes of equivalent designs"),
    _f("distinct_modes", "int", "distinct operating-mode sets"),
    _f("dp_runs", "int", "DP runs made"),
    _f("runtime_s", "num", "wall time", "s"),
    _opt("dp_options", "obj", "DPOptions of the run", shape=Shape(open=True)),
    _opt("objective", "obj", "what the ranking minimises", shape=Shape(open=True)),
)


#: The schemas, in the order of the docs page.
_ALL_SCHEMAS = (
    Schema("modes", 1, "Clutch states of one topology", ("hevpg modes TOPOLOGY --json",), Shape((
        _f("topology", "str", "topology name"),
        _f("states", "arr", "one entry per clutch state, by size then name", items=_MODE_STATE),
    ))),
    Schema("modes_presets", 1, "The bundled presets", ("hevpg modes --list --json",), Shape((
        _f("presets", "arr", "every preset name", items="str"),
        _f("groups", "obj", "preset names by group (key: thesis, production)", shape=Shape(values="arr")),
    ))),
    Schema("modes_symbolic", 1, "A and A* of one clutch state", ("hevpg modes TOPOLOGY --symbolic --json",), Shape((
        _f("topology", "str", "topology name"),
        _f("state", "arr", "engaged clutches", items="str"),
        _f("rows", "arr", "row labels of A: node groups, then the internal force F_ of each gear", items="str"),
        _f("A", "arr", "A = M A_o M^T, entries as sympy text", items="arr"),
        _f("A_star", "arr", "A* (output, engine, mg1, mg2), entries as sympy text", items="arr"),
        _f("A_star_static", "arr", "A* in the static limit epsilon -> 0", items="arr"),
    ))),
    Schema("enumerate", 1, "Summary of an enumeration", ("hevpg enumerate --json",), Shape((
        _f("pgs", "int", "planetary gears per layout"),
        _f("labelled_layouts", "int", "layouts before relabelling"),
        _f("unique_layouts", "int", "layouts up to relabelling the PGs"),
        _f("clutch_candidates", "int", "clutch candidates per layout"),
        _f("states", "int", "distinct clutch-state partitions"),
        _f("by_status", "obj", "states by status (useful, infeasible, redundant)", shape=Shape(values="int")),
        _f("by_type", "obj", "useful states by mode type (key: type number)", shape=Shape(values="int")),
        _f("layouts_by_type", "obj", "layouts reaching each mode type (key: type number)",
           shape=Shape(values="int")),
    ))),
    Schema("enumerate_table", 1, "Mode classification table", ("hevpg enumerate --table --json",), Shape((
        _f("layouts", "arr", "one row per unique layout; a cell per mode type (short name): the fewest "
           "engaged clutches reaching it, null when unreachable", items=Shape(open=True, values="int|str|null",
                                                                              fields=(
            _f("layout_id", "int", "layout index"),
            _f("layout", "str", "layout label (table: layout)"),
            _f("useful", "int", "useful clutch states (table: useful)"),
            _f("n_types", "int", "mode types reached (table: n_types)"),
        ))),
    ))),
    Schema("enumerate_designs", 1, "Designs reaching required modes", ("hevpg enumerate --reach ... --json",),
           Shape((
               _f("requirements", "arr", "each requirement: the mode types that satisfy it", items="arr"),
               _f("max_clutches", "int", "largest number of clutches"),
               _f("designs", "arr", "one entry per design", items=Shape((
                   _f("layout", "str", "layout label"),
                   _f("clutches", "arr", "its clutches", items="str"),
                   _f("states", "arr", "the clutch state meeting each requirement", items=Shape(open=True)),
                   _opt("file", "str", "topology file written (--save-designs)"),
               ))),
           ))),
    Schema("cycles", 1, "Drive-cycle summaries", ("hevpg cycles --json",), Shape((
        _f("cycles", "arr", "one entry per cycle", items=Shape((
            _f("name", "str", "cycle name (table: cycle)"),
            _f("duration_s", "num", "duration (table: duration)", "s"),
            _f("distance_km", "num", "distance (table: distance)", "km"),
            _f("max_speed_kmh", "num", "largest speed (table: max speed)", "km/h"),
            _f("mean_speed_kmh", "num", "mean speed (table: mean speed)", "km/h"),
            _f("dt_s", "num", "mean time step", "s"),
            _f("samples", "int", "samples"),
        ))),
    ))),
    Schema("maps", 1, "Files written by hevpg maps", ("hevpg maps --json",), Shape((
        _f("files", "arr", "paths of the PNG files written", items="str"),
    ))),
    Schema("draw", 1, "Lever diagrams written by hevpg draw", ("hevpg draw TOPOLOGY --json",), Shape((
        _f("topology", "str", "topology name"),
        _f("state", "str", "engaged clutches of the drawing ('none', 'CL1+CL2' or 'all')"),
        _f("files", "arr", "paths of the SVG and PNG files written", items="str"),
    ))),
    Schema("report", 1, "A screening folder's report.html rebuilt", ("hevpg report DIR --json",), Shape((
        _f("report", "str", "path of report.html"),
        _f("kind", "str", "screen or sizing"),
        _f("rows", "int", "rows of the all-classes table"),
        _f("top_rows", "int", "rows of the top table"),
        _f("certified", "bool|null", "the certificate re-checked from the CSV (null: cannot be checked)"),
        _f("why", "str", "the reason of the certificate"),
        _opt("best", "obj|null", "the best row (design, objective_g, total_fuel_g, lower_bound_g, gap_pct)",
             shape=Shape(open=True)),
    ), open=True)),
    Schema("dp", 1, "Totals of one minimum-fuel DP run", ("hevpg dp --json", "hevpg dp --out: <stem>.json"),
           Shape(_DP_CORE + (_opt("policy_provenance", "obj", "provenance of the policy <stem>.csv (files only)",
                                  shape=_POLICY_PROVENANCE),), open=True)),
    Schema("nlp", 1, "Totals of one local NLP run", ("hevpg nlp --json", "hevpg nlp --out: <stem>.json"),
           Shape(open=True, fields=(
               _f("topology", "str", "topology name"),
               _f("cycle", "str", "cycle name"),
               _opt("total_fuel_g", "num|null", "engine fuel plus equivalent fuel", "g"),
               _opt("policy_provenance", "obj", "provenance of the policy <stem>.csv (files only)",
                    shape=_POLICY_PROVENANCE),
           ))),
    Schema("compare", 1, "Topologies side by side on one cycle",
           ("hevpg compare --json", "hevpg compare --out: compare_<cycle>.json"), Shape((
               _f("cycle", "str", "cycle name"),
               _f("soc_final", "str", "final-SoC condition of the primary run"),
               _f("runtime_s", "num", "wall time", "s"),
               _f("results", "arr", "one entry per topology: its DP totals (schema dp) and the comparison "
                  "columns", items=Shape(_DP_CORE[:1] + (
                      _opt("saving_vs_first_pct", "num|null", "saving against the first topology", "%"),
                      _opt("accounting", "obj", "the free-final-SoC run (thesis accounting)",
                           shape=Shape(open=True)),
                      _opt("error", "str", "why the topology failed"),
                  ), open=True)),
           ), open=True)),
    Schema("simulate", 1, "One forward simulation",
           ("hevpg simulate --json", "hevpg simulate --out: <stem>.json"), _SIM_SHAPE),
    Schema("simulate_all", 1, "Every preset simulated beside the thesis's Table 4.1",
           ("hevpg simulate --all --json",), Shape((
               _f("cycle", "str", "cycle name"),
               _f("supervisor", "str", "supervisor"),
               _f("dp_shift_cost_g", "num", "shift cost of the DP policies", "g"),
               _f("rows", "arr", "one row per preset (the columns of the table)", items=Shape(open=True)),
           ))),
    Schema("policy", 1, "Provenance of a policy CSV", ("hevpg simulate --out: <stem>_policy.json",), Shape((
        _f("policy_provenance", "obj", "what the policy <stem>_policy.csv was computed for",
           shape=_POLICY_PROVENANCE),
    ))),
    Schema("screen", 1, "A certified screening", ("hevpg screen --json", "hevpg screen --out: screen.json",
                                                  "hevpg merge-parts --json", "hevpg merge-parts DIR: screen.json"),
           Shape(_SCREEN_COMMON + (
               _f("rows", "arr", "the top design classes", items=_SCREEN_ROW),
               _f("weights", "arr", "cycle weights of the objective", items="num"),
               _f("soc_final", "str", "final-SoC condition"),
               _f("presets", "arr", "the presets placed in the ranking", items=Shape(open=True)),
               _f("fewer", "obj|null", "best design with one gear fewer (--compare-with)", shape=Shape(open=True)),
               _opt("ranked", "arr", "the --rank topologies placed in the ranking", items=Shape(open=True)),
               _opt("part", "obj", "this run is part I of N of a space screened in parts (hevpg screen --part): "
                    "index, count, layouts, layouts_of_space, top, top_per_group, space", shape=Shape(open=True)),
               _opt("parts", "obj", "merged from the parts of a space (hevpg merge-parts): count, present, "
                    "missing, complete, what the CSV holds", shape=Shape(open=True)),
               _opt("best_per_clutches", "arr", "the rows certified best of their clutch count (--top-per-group)",
                    items=Shape((
                        _f("n_clutches", "int", "clutches of the design"),
                        _f("clutch_rank", "int", "rank among the designs with as many clutches"),
                        _f("rank", "int", "overall rank"),
                        _f("design", "str", "design label"),
                        _f("total_fuel_g", "num|null", "engine fuel plus equivalent fuel", "g"),
                        _f("objective_g", "num|null", "ranked objective", "g"),
                    ), open=True)),
           ))),
    Schema("sizing", 1, "A screening with sizing variables",
           ("hevpg screen --ratio-grid/--final-drive/... --json", "hevpg screen ... --out: sizing.json"),
           Shape(_SCREEN_COMMON + (_f("rows", "arr", "the top rows", items=Shape(open=True)),), open=True)),
    Schema("performance", 1, "Vehicle performance of one design",
           ("hevpg performance --json", "hevpg performance --out: performance_<topology>.json"),
           Shape(open=True, fields=(
               _f("topology", "str", "topology name"),
               _f("vehicle", "str|null", "vehicle file"),
               _f("soc", "num", "state of charge held", "-"),
               _f("grid", "str", "grid name"),
               _f("accel_times_s", "obj", "acceleration time per span (key: '0-100' km/h)", "s",
                  shape=Shape(values="num|null")),
               _f("top_speed_kmh", "num", "top speed", "km/h"),
               _f("top_speed_limit", "str", "what sets the top speed"),
               _f("gradeability_pct", "obj", "steady gradeability per speed (key: km/h)", "%",
                  shape=Shape(values="num|null")),
               _f("launch_force_n", "num", "tractive force at rest", "N"),
               _f("launch_mode", "str", "the mode giving it"),
               _f("mass_kg", "num", "vehicle mass", "kg"),
               _f("launch_effective_mass_kg", "num", "mass plus rotating inertia at launch", "kg"),
               _f("battery_limited_kmh", "arr", "grid speeds where the battery limits the force", "km/h",
                  items="num"),
               _f("follow", "obj", "per cycle: followable, seconds_short [s], unmet_times_s [s]",
                  shape=Shape(open=True)),
               _f("runtime_s", "num", "wall time", "s"),
               _opt("requirements", "arr", "each requirement: text, value, unit, passed", items=Shape(open=True)),
               _opt("requirements_met", "bool", "every requirement passed (--json with --require)"),
           ))),
    Schema("component_map", 1, "Provenance of a component-map CSV",
           ("export_engine_map / export_motor_map: <file>.json beside <file>.csv",), Shape((
               _f("description", "str", "what the table is and what it was tabulated from"),
               _f("columns", "obj", "unit of each column (key: column name)", shape=Shape(values="str")),
           ))),
)


#: Every output schema by name.
SCHEMAS: dict[str, Schema] = {s.name: s for s in _ALL_SCHEMAS}


def stamped(name: str, obj: dict) -> dict:
    """``obj`` with ``"schema_version"`` of schema ``name`` as its first key.

    Parameters
    ----------
    name : str
        A key of :data:`SCHEMAS`.
    obj : dict
        The output object.

    Returns
    -------
    dict
        A new dict; ``obj`` is not changed.
    """
    rest = {k: v for k, v in obj.items() if k != SCHEMA_VERSION_KEY}
    return {SCHEMA_VERSION_KEY: SCHEMAS[name].version, **rest}


def _type_of(types: str) -> Any:
    names = [_TYPES[t] for t in types.split("|")]
    return names[0] if len(names) == 1 else names


def _shape_schema(shape: Shape) -> dict:
    out: dict[str, Any] = {"type": "object"}
    if shape.fields:
        out["properties"] = {f.name: _field_schema(f) for f in shape.fields}
        required = [f.name for f in shape.fields if f.required]
        if required:
            out["required"] = required
    if shape.values is not None:
        out["additionalProperties"] = {"type": _type_of(shape.values)}
    else:
        out["additionalProperties"] = shape.open
    return out


def _field_schema(field: Field) -> dict:
    out: dict[str, Any] = {"description": field.text + (f" [{field.unit}]" if field.unit else "")}
    out["type"] = _type_of(field.types)
    if field.shape is not None:
        out.update({k: v for k, v in _shape_schema(field.shape).items() if k != "type"})
    if field.items is not None:
        out["items"] = (_shape_schema(field.items) if isinstance(field.items, Shape)
                        else {"type": _type_of(field.items)})
    return out


def json_schema(name: str) -> dict:
    """The JSON Schema (draft 2020-12) of schema ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`SCHEMAS`.

    Returns
    -------
    dict
        ``schema_version`` required and equal to the schema's version.
    """
    schema = SCHEMAS[name]
    body = _shape_schema(schema.shape)
    body["properties"] = {SCHEMA_VERSION_KEY: {"const": schema.version, "description": "version of this schema"},
                          **body.get("properties", {})}
    body["required"] = [SCHEMA_VERSION_KEY, *body.get("required", [])]
    return {"$schema": DIALECT, "$id": f"hevpg_modes/data/schemas/{name}.schema.json",
            "title": f"{schema.title} (version {schema.version})",
            "description": "; ".join(schema.outputs), **body}


def _field_rows(shape: Shape, prefix: str = "") -> list[str]:
    rows = []
    for f in shape.fields:
        types = " or ".join(_TYPES[t] for t in f.types.split("|"))
        text = f.text.replace("|", "\\|")  # a bar would end the table cell
        rows.append(f"| `{prefix}{f.name}` | {types} | {f.unit or '-'} | {'yes' if f.required else 'no'} | {text} |")
        nested = f.items if isinstance(f.items, Shape) else f.shape
        if nested is not None:
            rows += _field_rows(nested, f"{prefix}{f.name}{'[]' if isinstance(f.items, Shape) else ''}.")
    return rows


def schemas_markdown() -> str:
    """The reference part of ``docs/json_schemas.md``: one section per schema, a table of its fields.

    Returns
    -------
    str
        Markdown text.
    """
    parts = []
    for s in SCHEMAS.values():
        closed = "closed (no other keys)" if not s.shape.open else "open (other keys allowed)"
        parts.append(f"### `{s.name}` (version {s.version})\n\n{s.title}; {closed}. Carried by: "
                     + ", ".join(f"`{o}`" for o in s.outputs)
                     + f". Schema file: `data/schemas/{s.name}.schema.json`.\n\n"
                     "| key | type | unit | always | meaning |\n|---|---|---|---|---|\n"
                     + "\n".join(_field_rows(s.shape)) + "\n")
    return "\n".join(parts)


def write_schema_files(folder: str | os.PathLike[str]) -> list[Path]:
    """Write every schema as ``<folder>/<name>.schema.json`` (how ``data/schemas/`` is made).

    Parameters
    ----------
    folder : path-like
        Output folder (created if needed).

    Returns
    -------
    list of pathlib.Path
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return [write_text_atomic(folder / f"{name}.schema.json", schema_file_text(name)) for name in SCHEMAS]


def schema_file_text(name: str) -> str:
    """The text :func:`write_schema_files` writes for schema ``name`` (compared with the published file).

    Parameters
    ----------
    name : str
        A key of :data:`SCHEMAS`.

    Returns
    -------
    str
        :func:`json_schema` as indented JSON, a newline at the end.
    """
    return json.dumps(json_schema(name), indent=2) + "\n"
