"""The references a screening is compared with: the bundled presets of its gear count, and the best design with one gear fewer.

* **Presets** (:data:`~hevpg_modes.constants.THESIS_PRESETS` with the
  screened gear count): each is DP-evaluated on the screened cycles (same
  grid, SoC condition, shift cost and weights), and its design class is
  looked up in the screened space by its set of operating modes (the
  relation keys of :func:`~hevpg_modes.design.screening.modes_cache.relation_key`):
  when it is there, the preset's rank is that class's rank.
* **One gear fewer**: the rank-1 ``ok`` row of an earlier screening of the
  space with one gear fewer, read from its ``screen.json`` (``--compare-with
  FILE``; same cycles and weights, checked).

Each ranked row gets ``saving_vs_presets_pct`` (against the best preset of
the gear count) and ``saving_vs_fewer_pct`` (against the best design with
one gear fewer): ``100 (reference - row) / reference``, positive when the row
uses less fuel; None when the reference or the row's fuel is unknown.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import sympy as sp

from hevpg_modes.base.data_files import MAX_TABLE_BYTES, parse_json_text, path_excerpt, read_text_file
from hevpg_modes.constants import THESIS_PRESETS
from hevpg_modes.design.objective import OBJECTIVE_COLUMN, Objective
from hevpg_modes.design.screening.branch import scored
from hevpg_modes.design.screening.modes_cache import relation_key
from hevpg_modes.design.screening.result import ResultStore
from hevpg_modes.design.screening.runner import Runner
from hevpg_modes.design.screening.space import ScreenSpec, space_layouts
from hevpg_modes.design.screening.tasks import class_id, dp_topology
from hevpg_modes.energy.operating_modes import modes_for
from hevpg_modes.errors import DPOptionError
from hevpg_modes.gears.topology import Topology, load_topology
from hevpg_modes.layouts.identity import layout_of_topology
from hevpg_modes.layouts.layout import canonical_layout

__all__ = ["rank_text", "reference_runs", "best_design_has", "preset_names_for", "preset_tasks", "absence_note", "locate_presets", "place", "fewer_gear_reference", "add_savings"]


def preset_names_for(n_pgs: int) -> list[str]:
    """The bundled presets with ``n_pgs`` planetary gears.

    Parameters
    ----------
    n_pgs : int

    Returns
    -------
    list of str
    """

    return [name for name in THESIS_PRESETS if len(load_topology(name).gears) == n_pgs]


def preset_tasks(n_pgs: int) -> list[tuple[str, Topology]]:
    """``(name, topology)`` of each preset of the gear count (for :func:`~hevpg_modes.design.screening.run.dp_topology`).

    Parameters
    ----------
    n_pgs : int

    Returns
    -------
    list of (str, Topology)
    """

    return [(name, load_topology(name)) for name in preset_names_for(n_pgs)]


def absence_note(spec: ScreenSpec, topology: Topology) -> str:
    """Why a preset's design class is not in the space of ``spec`` (its layout, gear order or clutches).

    Parameters
    ----------
    spec : ScreenSpec
    topology : Topology

    Returns
    -------
    str
    """

    layout = layout_of_topology(topology)
    if layout is None:
        return "its components are not all on gear nodes (standalone shafts: see --disconnects)"
    if layout.n_pgs != spec.n_pgs:
        return f"it has {layout.n_pgs} gears"
    own = sorted(sp.Rational(g.ring_to_sun) for g in topology.gears)
    screened = sorted(sp.Rational(R, S) for R, S in spec.enumeration.ratios)
    if own != screened:
        text = ",".join(str(r) for r in own)
        return (f"its gear ratios ({text}) are not this space's ({','.join(str(r) for r in screened)}): "
                f"screen with --ratio {text}")
    layouts = set(space_layouts(spec))
    if layout in layouts:
        return f"its layout is in this space, its clutch set is not (it has {len(topology.clutches)} clutches)"
    if canonical_layout(layout) in {canonical_layout(lay) for lay in layouts}:
        return ("its layout is in this space with the gears numbered otherwise, so the ratios fall on other "
                "gears: --ratio-orders all includes it")
    return "its layout (component placement, links) is not in this space"


def locate_presets(presets: list, rows: list, class_relations: list, spec: ScreenSpec | None = None) -> list[dict]:
    """Each preset's result with its design class's rank in the screened space (None: not in the space).

    Parameters
    ----------
    presets : list of (str, Topology, dict)
        Name, topology and :func:`~hevpg_modes.design.screening.run.dp_topology`
        result (with ``weighted_g`` and ``objective_g``).
    rows : list of dict
        Ranked rows (with ``_index``, ``rank``).
    class_relations : list of frozenset
        Relation keys of the operating modes of each class.
    spec : ScreenSpec, optional
        The space: a preset not in it gets a ``note`` saying why (:func:`absence_note`).

    Returns
    -------
    list of dict
        ``name``, ``status``, ``total_fuel_g``, ``fuel_g_by_cycle``,
        ``shortfall_s``, ``in_space`` (with ``note`` when False and ``spec`` is given), ``rank``, ``design`` and
        ``rank_certified``: every class that could beat the preset (its
        bound is below the preset's objective) was DP-evaluated, so ``rank`` is
        exact; otherwise ``rank`` is a lower limit (1 + the evaluated
        classes with a lower objective) and ``rank_upper`` an upper limit
        (``rank`` + ``undetermined_classes``, the classes not evaluated whose
        bound is below the preset's objective): the rank is certified to lie
        in ``[rank, rank_upper]``.  A topology whose class holds a better
        design (a one-way brake placed in the class of the same clutches as
        ordinary brakes) ranks behind that design.
    """

    where = {rel: i for i, rel in enumerate(class_relations)}
    row_of = {row["_index"]: row for row in rows}
    out = []
    for name, topo, r in presets:
        cls = where.get(frozenset(relation_key(m) for m in modes_for(topo)))
        row = row_of.get(cls) if cls is not None else None
        value = r[OBJECTIVE_COLUMN]
        rank, rank_upper, undetermined = place(row, value, r["status"], rows)
        certified = row is not None and value is not None and undetermined == 0
        out.append({"rank_certified": bool(certified), "name": name, "status": r["status"], "total_fuel_g": r["weighted_g"],
                    OBJECTIVE_COLUMN: value, "fuel_g_by_cycle": dict(r["fuel_g_by_cycle"]), "shortfall_s": float(r["shortfall_s"]),
                    "in_space": row is not None, "rank": rank, "rank_upper": rank_upper,
                    "undetermined_classes": undetermined,
                    "design": None if row is None else row["design"]})
        if row is None and spec is not None:
            out[-1]["note"] = absence_note(spec, topo)
    return out


def place(row: dict | None, value: float | None, status: str, rows: Sequence[dict],
          undetermined: int | None = None, in_space: bool | None = None) -> tuple:
    """``(rank, rank_upper, undetermined)`` of a placed topology whose class's row is ``row``.

    ``undetermined``: the ok classes not evaluated whose bound is below ``value``
    (counted among ``rows`` unless given: a merge of parts counts them over
    every part).  A topology that follows the cycle is ranked by its own
    total (its row's rank when it is its class's design), and
    ``rank_upper = rank + undetermined``; one that does not keeps its class's
    rank and no upper limit, so it has no rank when its class has no row.

    Parameters
    ----------
    row : dict or None
        The ranked row of the topology's class (None: not among ``rows``).
    value : float or None [g]
        The topology's own objective.
    status : str
        The topology's own DP status.
    rows : sequence of dict
        The ranked rows (``status``, ``evaluated``, ``lower_bound_g``, ``rank`` and the objective).
    undetermined : int, optional
    in_space : bool, optional
        Whether the class is in the space; default ``row is not None``.  A
        merge of parts keeps only the best-ranked unevaluated rows, so a
        class in the space may have no row there.

    Returns
    -------
    tuple
    """
    if not (row is not None if in_space is None else in_space):
        return None, None, None
    if value is None:
        return (int(row["rank"]) if row is not None else None), None, None
    if undetermined is None:
        undetermined = sum(1 for o in rows if o["status"] == "ok" and not o["evaluated"]
                           and o["lower_bound_g"] is not None and o["lower_bound_g"] < value)
    if status != "ok":
        # Not a design that follows the cycle: its class's place among the rows, as ranked (none without a row)
        return (int(row["rank"]), None, undetermined) if row is not None else (None, None, None)
    own = row.get(OBJECTIVE_COLUMN) if row is not None else None
    if row is not None and row["evaluated"] and own is not None and abs(own - value) <= 1e-9 * max(abs(value), 1.0):
        rank = int(row["rank"])  # the topology is its class's design: its row's rank (ties share it)
    else:
        rank = 1 + sum(1 for o in rows if o["status"] == "ok" and o["evaluated"]
                       and o[OBJECTIVE_COLUMN] is not None and o[OBJECTIVE_COLUMN] < value)
    return rank, rank + undetermined, undetermined


def fewer_gear_reference(path: str | os.PathLike[str], n_pgs: int, cycles: list, weights: list) -> dict:
    """The best ``ok`` design of a screening with one gear fewer, from its ``screen.json``.

    Parameters
    ----------
    path : str or Path
        ``screen.json`` written by ``hevpg screen --out`` (or ``--json`` output).
    n_pgs : int
        Gear count of the current screening (the file must have ``n_pgs - 1``).
    cycles : list of str
    weights : list of float

    Returns
    -------
    dict
        ``design``, ``total_fuel_g``, ``fuel_g_by_cycle``, ``pgs``, ``file``.

    Raises
    ------
    DPOptionError
        Unreadable file, another gear count, other cycles or weights, no ok row.
    """
    # The one safe reader: size checked before reading, depth, duplicate keys, no NaN (docs/errors.md).
    try:
        text = read_text_file(path, "--compare-with screen result", DPOptionError, MAX_TABLE_BYTES)
    except OSError as exc:
        raise DPOptionError(f"--compare-with: cannot read a screen result from {path}: {exc.strerror or exc}") from exc
    data = parse_json_text(text, f"--compare-with screen result {path_excerpt(path)}", DPOptionError)
    if not isinstance(data, dict) or "rows" not in data or "pgs" not in data:
        raise DPOptionError(f"--compare-with: {path} is not a screen result (hevpg screen --json)")
    if data["pgs"] != n_pgs - 1:
        raise DPOptionError(f"--compare-with: {path} screens {data['pgs']} PG(s); this screening needs {n_pgs - 1}")
    if list(data["cycles"]) != list(cycles):
        raise DPOptionError(f"--compare-with: {path} was screened on {data['cycles']}, not {list(cycles)}")
    if "weights" in data and [round(float(w), 12) for w in data["weights"]] != [round(w, 12) for w in weights]:
        raise DPOptionError(f"--compare-with: {path} has weights {data['weights']}, not {list(weights)}")
    ok = [r for r in data["rows"] if r.get("status") == "ok" and r.get("total_fuel_g") is not None]
    if not ok:
        raise DPOptionError(f"--compare-with: {path} has no design that follows its cycles")
    best = min(ok, key=lambda r: r["total_fuel_g"])
    return {"design": best["design"], "total_fuel_g": float(best["total_fuel_g"]),
            "fuel_g_by_cycle": dict(best["fuel_g_by_cycle"]), "pgs": int(data["pgs"]), "file": str(path)}


def _saving(reference, value):
    if reference is None or value is None or reference <= 0:
        return None
    return 100.0 * (reference - value) / reference


def add_savings(rows: list, presets: list, fewer: dict | None) -> None:
    """Fill ``saving_vs_presets_pct`` and ``saving_vs_fewer_pct`` of every row (in place).

    Parameters
    ----------
    rows : list of dict
    presets : list of dict
        :func:`locate_presets` output (the best ``ok`` one is the reference).
    fewer : dict or None
        :func:`fewer_gear_reference` output.
    """
    ok = [p["total_fuel_g"] for p in presets if p["status"] == "ok" and p["total_fuel_g"] is not None]
    best_preset = min(ok) if ok else None
    best_fewer = fewer["total_fuel_g"] if fewer else None
    for row in rows:
        value = row["total_fuel_g"] if row["status"] == "ok" else None
        row["saving_vs_presets_pct"] = _saving(best_preset, value)
        row["saving_vs_fewer_pct"] = _saving(best_fewer, value)


def reference_runs(tasks: Sequence[tuple[str, Topology]], kind: str, dp_args: tuple, runner: Runner,
                   store: ResultStore | None, objective: Objective,
                   names: Sequence[str]) -> list[tuple[str, Topology, dict]]:
    """``(name, topology, result)`` of each reference topology's DP, stored for resume like classes.

    Parameters
    ----------
    tasks : sequence of (str, Topology)
    kind : str
        ``preset`` or ``rank``: the prefix of the stored results' keys.
    dp_args : tuple
        Arguments of :func:`~hevpg_modes.design.screening.tasks.dp_topology` after the topology.
    runner : Runner
    store : ResultStore or None
    objective : Objective
    names : list of str
        Cycle names.

    Returns
    -------
    list of (str, Topology, dict)
    """
    # a rank file is keyed by its content too: two files of one name are two references
    keys = [f"{kind}:{name}" if kind == "preset" else f"{kind}:{name}:{class_id((repr(topo.to_dict()),))}"
            for name, topo in tasks]
    done = store.load_results() if store is not None else {}
    todo = [(key, topo) for key, (_, topo) in zip(keys, tasks) if key not in done]
    fresh = runner.map(dp_topology, [(topo,) + tuple(dp_args) for _, topo in todo], f"{kind}s") if todo else []
    for (key, _), r in zip(todo, fresh):
        done[key] = r
        if store is not None:
            store.append_result(key, r)
    return [(name, topo, scored(done[key], objective, names, len(topo.clutches))) for key, (name, topo) in zip(keys, tasks)]


def best_design_has(rows: Sequence[dict], entry: dict) -> dict:
    """The best design of the space and what it has that a ranked topology's class lacks.

    Parameters
    ----------
    rows : sequence of dict
        The ranked rows.
    entry : dict
        A :func:`~hevpg_modes.design.screening.references.locate_presets` entry.

    Returns
    -------
    dict
        ``best_design``, ``best_objective_g`` [g] and ``best_has``: the mode
        types (1-14) of the best class that the topology's class lacks, and
        the clutch and effective gear counts of both (None when the topology
        is not in the space).
    """
    best = next((r for r in rows if r["status"] == "ok" and r["evaluated"]), None)
    if best is None:
        return {"best_design": None, "best_objective_g": None, "best_has": None}
    mine = next((r for r in rows if r["design"] == entry.get("design")), None)
    has = None if mine is None else {
        "mode_types_it_lacks": sorted(set(best["mode_types"]) - set(mine["mode_types"])),
        "mode_types_only_it_has": sorted(set(mine["mode_types"]) - set(best["mode_types"])),
        "clutches": {"best": best["n_clutches"], "it": mine["n_clutches"]},
        "gears_carrying_torque": {"best": best["n_pgs_effective"], "it": mine["n_pgs_effective"]},
    }
    return {"best_design": best["design"], "best_objective_g": best[OBJECTIVE_COLUMN], "best_has": has}


def rank_text(entry: dict) -> str:
    """A placed topology's rank in words: ``rank 7``, or the certified interval ``rank 7-59 (52 classes undetermined)``.

    Parameters
    ----------
    entry : dict
        A :func:`locate_presets` entry in the space (``rank``, ``rank_certified``, ``rank_upper``,
        ``undetermined_classes``).

    Returns
    -------
    str
    """
    if entry.get("rank_certified") or entry.get("rank_upper") is None:
        return f"rank {entry['rank']}" + ("" if entry.get("rank_certified") else " (a lower limit)")
    return (f"rank {entry['rank']}-{entry['rank_upper']} (certified interval: {entry['undetermined_classes']} classes "
            "with a bound below its total not DP-evaluated)")
