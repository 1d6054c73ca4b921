"""The ranked result of a screening (:class:`ScreenResult`) and the resumable store of evaluated classes."""

from __future__ import annotations

import hashlib
import json
import pickle
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from hevpg_modes.design.objective import OBJECTIVE_COLUMN, STATUS_ORDER, Objective, rank_key
from hevpg_modes.design.screening.space import SpaceCheckpoint, paused_gc
from hevpg_modes.design.screening.tasks import class_id
from hevpg_modes.energy.dp.options import DPOptions
from hevpg_modes.gears.state_keys import default_final_drive_text

if TYPE_CHECKING:  # the types only
    from hevpg_modes.design.screening.bound import ClassBounds, ModeTable
    from hevpg_modes.design.screening.space import DesignRecord, DesignSpace, ScreenSpec, SpacePart
    from hevpg_modes.gears.topology import Topology

__all__ = ["ScreenResult", "build_rows", "mark_ranks", "mark_certificates", "pruned_floors", "ResultStore", "STATUS_ORDER", "transition_tag",
           "NO_CERTIFICATE", "csv_certificates"]

#: ``certificate`` of an uncertified row in ``screen.csv`` (None in the JSON).  A word, not an empty
#: cell: a column empty in all but a few of many rows makes ``pandas.read_csv`` warn of mixed types.
NO_CERTIFICATE = "none"


def csv_certificates(values: Iterable[object]) -> list[str]:
    """The ``certificate`` column as ``screen.csv`` writes it (None -> :data:`NO_CERTIFICATE`).

    Parameters
    ----------
    values : iterable of str, None or NaN

    Returns
    -------
    list of str
    """
    return [NO_CERTIFICATE if v is None or (isinstance(v, float) and np.isnan(v)) else str(v) for v in values]

#: Format of the saved design space and its chunks: raised when the pickled classes change (a saved space of
#: another format is built again rather than read wrongly).
_SPACE_FORMAT = 1
#: Row fields ``to_json(details=True)`` adds.
_DETAIL_ROW_KEYS = ("saving_vs_presets_pct", "saving_vs_fewer_pct", "mode_types", "time_per_mode_type_s",
                    "lower_bound_g", "tie_with_previous")


def _class_row(space, i, bounds, weighted_lb, results, names, dts, table, class_modes) -> dict:
    cls = space.classes[i]
    rep = cls.representative
    n = space.spec.n_pgs
    r = results.get(i)
    if r is not None:
        status = r["status"]
    elif not bounds.followable[i]:
        status = "shortfall"
    elif bounds.soc_infeasible[i]:
        status = "infeasible"
    else:
        status = "ok"
    total = r["weighted_g"] if r is not None else None
    value = r[OBJECTIVE_COLUMN] if r is not None else None
    lb = float(weighted_lb[i]) if np.isfinite(weighted_lb[i]) else None
    shortfall_s = r["shortfall_s"] if r is not None else float(bounds.unmet_steps[i] @ np.asarray(dts))
    types = sorted({t for t in (table.mode_types[m] for m in class_modes[i]) if t is not None})
    return {
        "class_id": class_id(cls.keys),
        "design": rep.name,
        "members": [m.name for m in cls.members],
        "n_members": len(cls.members),
        "n_pgs_effective": n - max(m.idle_gears for m in cls.members),
        "idle_gears": rep.idle_gears,
        "n_clutches": len(rep.clutches),
        "status": status,
        "evaluated": r is not None,
        "total_fuel_g": total,
        OBJECTIVE_COLUMN: value,
        "fuel_g_by_cycle": dict(r["fuel_g_by_cycle"]) if r is not None else {nm: None for nm in names},
        "lower_bound_g": lb,
        "gap_pct": r.get("gap_pct") if r is not None and status == "ok" else None,
        "shortfall_s": float(shortfall_s),
        "max_shortfall_nm": r["max_shortfall_nm"] if r is not None else None,
        "missed_wheel_energy_kj": r["missed_wheel_energy_kj"] if r is not None else None,
        "mode_types": types,
        "time_per_mode_type_s": r["time_per_mode_type_s"] if r is not None else {},
        "_index": i,
    }


def build_rows(space: DesignSpace, bounds: ClassBounds, weighted_lb: np.ndarray, results: Mapping[int, dict],
               names: Sequence[str], table: ModeTable, class_modes: Sequence[Sequence[int]],
               dts: Sequence[float]) -> list[dict]:
    """One row per design class, ranked (see :class:`ScreenResult`).

    Parameters
    ----------
    space : DesignSpace
    bounds : ClassBounds
    weighted_lb : array [g]
        Lower bound of each class's objective.
    results : dict
        Class index -> :func:`~hevpg_modes.design.screening.run.dp_design` result with
        ``weighted_g`` and ``objective_g`` (:func:`~hevpg_modes.design.screening.branch.scored`).
    names : list of str
        Cycle names.
    table : ModeTable
    class_modes : list of list of int
    dts : list of float
        Step of each cycle [s].

    Returns
    -------
    list of dict
    """
    rows = [_class_row(space, i, bounds, weighted_lb, results, names, dts, table, class_modes)
            for i in range(len(space.classes))]
    rows.sort(key=rank_key)
    mark_ranks(rows)
    return rows


def mark_ranks(rows: list[dict]) -> None:
    """Number rows already in the ranking's order (``rank`` from 1) and set each one's ``tie_with_previous`` (in place).

    A row ties with the one above when both are evaluated ``ok`` rows and it
    lies within the larger of their DPs' certified gaps (``gap_pct``, None: 0).

    Parameters
    ----------
    rows : list of dict
        Ranked rows (``evaluated``, ``status``, ``gap_pct`` and :data:`OBJECTIVE_COLUMN`).
    """
    prev = None
    for rank, row in enumerate(rows, 1):
        row["rank"] = rank
        tie = False
        if prev is not None and row["evaluated"] and prev["evaluated"] and row["status"] == prev["status"] == "ok":
            gap = max(row["gap_pct"] or 0.0, prev["gap_pct"] or 0.0)
            tie = row[OBJECTIVE_COLUMN] <= prev[OBJECTIVE_COLUMN] * (1 + gap / 100.0)
        row["tie_with_previous"] = bool(tie)
        prev = row


def pruned_floors(rows: Iterable[Mapping[str, Any]]) -> tuple[float, dict[int, float]]:
    """The lowest bound of the ``ok`` classes not DP-evaluated: overall and per clutch count.

    Parameters
    ----------
    rows : iterable of mapping
        Rows with ``status``, ``evaluated``, ``lower_bound_g`` and ``n_clutches``.

    Returns
    -------
    overall : float [g]
        inf when every ``ok`` class was evaluated.
    by_count : dict
        Clutch count -> the lowest bound of that count's unevaluated ``ok`` classes.
    """
    by_count: dict[int, float] = {}
    for row in rows:
        if row["status"] != "ok" or row["evaluated"]:
            continue
        lb = row.get("lower_bound_g")
        lb = np.inf if lb is None or lb != lb else float(lb)  # empty: the bound was not finite
        g = int(row["n_clutches"])
        by_count[g] = min(by_count.get(g, np.inf), lb)
    return min(by_count.values(), default=np.inf), by_count


def mark_certificates(rows: list[dict], top: int, top_per_group: int,
                      floors: tuple[float, Mapping[int, float]] | None = None) -> None:
    """Set each ranked row's ``clutch_rank`` and ``certificate`` (in place).

    The first ``top`` ``ok`` rows are certified (``"top"``); with
    ``top_per_group`` the first ``top_per_group`` evaluated ``ok`` rows of each
    clutch count too (``"clutches"``).  A row is certified only when it is
    DP-evaluated and its objective is at most the lowest bound of every ``ok``
    class left unevaluated (of its clutch count, for ``"clutches"``): no such
    class can then be better, so its rank is exact.  The branch and bound
    prunes a class only when its bound exceeds the k-th best, so every top
    row of a whole screening passes; the check matters for a part whose
    pruning used other parts' results, and for the merge, which re-checks
    the certificates from the rows themselves.

    Parameters
    ----------
    rows : list of dict
        :func:`build_rows`'s rows, ranked.
    top : int
    top_per_group : int
        0: no group certificates.
    floors : (float, dict), optional
        :func:`pruned_floors` of every class ranked (default: of ``rows``; the
        merge passes those of every class no part evaluated, most of them not
        among its rows).
    """
    overall, by_count = pruned_floors(rows) if floors is None else floors
    n_ok = 0
    per_count: dict[int, int] = {}
    for row in rows:
        row["clutch_rank"], row["certificate"] = None, None
        if row["status"] != "ok":
            continue
        n_ok += 1
        g = int(row["n_clutches"])
        per_count[g] = per_count.get(g, 0) + 1
        row["clutch_rank"] = per_count[g]
        if not row["evaluated"] or row[OBJECTIVE_COLUMN] is None:
            continue
        value = float(row[OBJECTIVE_COLUMN])
        if n_ok <= top and value <= overall:
            row["certificate"] = "top"
        elif per_count[g] <= top_per_group and value <= by_count.get(g, np.inf):
            row["certificate"] = "clutches"


@dataclass
class ScreenResult:
    """Every design class of a space, ranked best first.

    Ranking: designs that follow every cycle and meet the SoC condition
    (``ok``) by weighted total fuel (evaluated ones; then the pruned ones by
    their lower bound, which already exceeds the ``top``-th best), then
    ``shortfall`` designs by seconds short, then ``infeasible`` ones
    (:func:`~hevpg_modes.design.objective.rank_key`, on the objective).  The
    first ``top`` ``ok`` rows are exactly those of a DP of every design.

    Attributes
    ----------
    spec : ScreenSpec
    cycles : list of str
    weights : list of float
    soc_final : str
    top_k : int
    rows : list of dict
    space : DesignSpace
    counts : dict
        ``designs``, ``design_classes``, ``distinct_modes``, ``dp_runs``, ``runtime_s``.
    presets : list of dict
        The bundled presets of the gear count: fuel, status, and ``rank`` of
        their class in this space (None: not in it), see
        :func:`~hevpg_modes.design.screening.references.locate_presets`.
    fewer : dict or None
        The best design with one gear fewer (``compare_with``).
    options : DPOptions or None
        The DP's options of the run.
    objective : Objective or None
        What the ranking minimises.
    ranked : list of dict
        The topologies of ``screen(rank=...)``: as :attr:`presets`, plus
        ``best_design``, ``best_objective_g`` and ``best_has``
        (:func:`~hevpg_modes.design.screening.run.best_design_has`).
    top_per_group : int
        The best ``top_per_group`` of each clutch count are certified too
        (rows ``certificate == "clutches"``, :meth:`best_per_clutches`); 0: off.
    part : dict or None
        The run is one part of a space screened in parts (``hevpg screen --part I/N``):
        ``index``, ``count``, ``layouts``, ``layouts_of_space``, ``top``,
        ``top_per_group`` and ``space`` (the whole space's options, the same
        text in every part); written to ``screen.json`` for
        :mod:`hevpg_modes.io.outputs.merge`.  None: the whole space.
    """

    spec: ScreenSpec
    cycles: list
    weights: list
    soc_final: str
    top_k: int
    rows: list
    space: DesignSpace
    counts: dict
    presets: list = field(default_factory=list)
    fewer: dict | None = None
    options: DPOptions | None = None
    objective: Objective | None = None
    ranked: list[dict] = field(default_factory=list)
    top_per_group: int = 0
    part: dict | None = None

    def best_per_clutches(self) -> list[dict]:
        """The rows certified best of their clutch count (``top_per_group``), by clutch count then rank.

        Returns
        -------
        list of dict
            ``n_clutches``, ``clutch_rank``, ``rank``, ``design``, ``total_fuel_g``, ``objective_g``.
        """
        out = [{"n_clutches": int(r["n_clutches"]), "clutch_rank": r["clutch_rank"], "rank": r["rank"],
                "design": r["design"], "total_fuel_g": r["total_fuel_g"], OBJECTIVE_COLUMN: r[OBJECTIVE_COLUMN]}
               for r in self.rows if r.get("certificate") is not None and r["clutch_rank"] <= self.top_per_group]
        return sorted(out, key=lambda e: (e["n_clutches"], e["clutch_rank"]))

    def to_frame(self) -> pd.DataFrame:
        """One row per design class (members joined by ``"; "``), ranked, as ``screen.csv`` holds it.

        ``certificate`` is :data:`NO_CERTIFICATE` where the JSON row's is None.

        Returns
        -------
        pandas.DataFrame
        """

        recs = []
        for row in self.rows:
            rec = {k: v for k, v in row.items() if not k.startswith("_") and k not in ("fuel_g_by_cycle", "time_per_mode_type_s")}
            rec["members"] = "; ".join(row["members"])
            rec["mode_types"] = ",".join(map(str, row["mode_types"]))
            for nm in self.cycles:
                rec[f"fuel_g_{nm}"] = row["fuel_g_by_cycle"].get(nm)
            recs.append(rec)
        frame = pd.DataFrame(recs)
        if "certificate" in frame:
            frame["certificate"] = csv_certificates(frame["certificate"])
        return frame

    def top(self, k: int | None = None) -> list[dict]:
        """The first ``k`` ranked rows (default :attr:`top_k`).

        Parameters
        ----------
        k : int, optional

        Returns
        -------
        list of dict
        """
        return self.rows[: self.top_k if k is None else k]

    def pareto(self) -> pd.DataFrame:
        """Best evaluated total per (effective gear count, clutch count), and whether it is on the front.

        Returns
        -------
        pandas.DataFrame
            Columns ``n_pgs_effective``, ``n_clutches``, ``total_fuel_g``,
            ``design``, ``on_front`` (no design with fewer or as many clutches
            and as many gears is better).
        """

        f = self.to_frame()
        f = f[(f["status"] == "ok") & f["evaluated"]]
        if f.empty:
            return pd.DataFrame(columns=["n_pgs_effective", "n_clutches", "total_fuel_g", "design", "on_front"])
        best = f.sort_values("total_fuel_g").groupby(["n_pgs_effective", "n_clutches"], as_index=False).first()
        best = best[["n_pgs_effective", "n_clutches", "total_fuel_g", "design"]].sort_values(["n_pgs_effective", "n_clutches"])
        front = []
        for _, g in best.groupby("n_pgs_effective"):
            running = np.inf
            for v in g["total_fuel_g"]:
                front.append(v < running)
                running = min(running, v)
        best["on_front"] = front
        return best.reset_index(drop=True)

    def design(self, i: int) -> DesignRecord:
        """The first member of ranked row ``i`` (0-based).

        Parameters
        ----------
        i : int

        Returns
        -------
        DesignRecord
            Its ``to_topology()`` gives a topology ``hevpg dp`` loads.
        """
        return self.space.classes[self.rows[i]["_index"]].representative

    def topology(self, i: int) -> Topology:
        """The :class:`~hevpg_modes.gears.topology.Topology` of ranked row ``i`` (named ``screen-<rank>``).

        Parameters
        ----------
        i : int

        Returns
        -------
        Topology
        """
        fd = self.spec.enumeration.final_drive
        return self.design(i).to_topology(self.spec.enumeration.ratios, name=f"screen-{i + 1}",
                                          final_drive=None if fd == default_final_drive_text() else fd)

    def to_json(self, k: int | None = None, details: bool = False) -> dict:
        """The ``hevpg screen --json`` object (``k`` rows, default :attr:`top_k`).

        Parameters
        ----------
        k : int, optional
        details : bool
            Also ``weights``, ``presets``, ``fewer`` and, per row, the two
            saving columns and the seconds per mode type (``screen.json`` of
            ``--out``; ``--json`` prints the object without them).

        Returns
        -------
        dict
        """
        rows = []
        for i, row in enumerate(self.top(k)):
            rows.append({
                "rank": row["rank"], "class_id": row["class_id"], "design": row["design"],
                "members": list(row["members"]),
                "n_pgs_effective": int(row["n_pgs_effective"]), "idle_gears": int(row["idle_gears"]),
                "n_clutches": int(row["n_clutches"]), "status": row["status"],
                "total_fuel_g": row["total_fuel_g"], OBJECTIVE_COLUMN: row[OBJECTIVE_COLUMN],
                "fuel_g_by_cycle": dict(row["fuel_g_by_cycle"]),
                "shortfall_s": float(row["shortfall_s"]),
                "missed_wheel_energy_kj": float(row["missed_wheel_energy_kj"] or 0.0),
                "gap_pct": row["gap_pct"], "certificate": row.get("certificate"),
                "topology": self.topology(i).to_dict(),
            })
            if details:
                rows[-1].update({key: row.get(key) for key in _DETAIL_ROW_KEYS})
        c = self.counts
        out = {"pgs": self.spec.n_pgs, "max_clutches": self.spec.max_clutches, "cycles": list(self.cycles),
                "designs": c["designs"], "design_classes": c["design_classes"], "distinct_modes": c["distinct_modes"],
                "dp_runs": c["dp_runs"], "runtime_s": float(c["runtime_s"]), "rows": rows}
        if self.options is not None:
            out["dp_options"] = self.options.to_dict()
        if self.objective is not None:
            out["objective"] = self.objective.to_dict()
        if self.ranked:
            out["ranked"] = list(self.ranked)
        if self.top_per_group:
            out["best_per_clutches"] = self.best_per_clutches()
        if self.part is not None:
            out["part"] = dict(self.part)
        if details:
            out.update(weights=list(self.weights), soc_final=self.soc_final, presets=list(self.presets),
                       fewer=self.fewer)
        return out


def transition_tag(transition_costs: str) -> str:
    """The resume-folder tag of the DP's transition costs (empty for ``off``, which keeps older folders valid).

    Parameters
    ----------
    transition_costs : {"off", "physical"}

    Returns
    -------
    str
    """
    return "" if transition_costs == "off" else f"transition_costs={transition_costs}"


class ResultStore(SpaceCheckpoint):
    """Files of a resumable screening: the design space, mode summaries and the DP result of every evaluated class.

    ``space.pkl`` is the finished design space (its classes), ``space-parts/``
    the finished chunks of a build that was interrupted, ``modes.pkl`` the
    mode summaries, ``classes.jsonl`` one line per DP-evaluated class.

    Everything lives in ``out_dir/.screen-<signature>/`` where the signature
    hashes the options that change results, so another screening in the same
    directory never reuses them.

    Parameters
    ----------
    out_dir : str or Path
    spec, cycles, weights, soc_final, shift_cost_g, grid
        The options of :func:`~hevpg_modes.design.screening.run.screen`.
    tag : str
        What else changes the results (a sizing variant's machine scales);
        empty for the plain screening, whose folder name it leaves unchanged.
    """

    def __init__(self, out_dir, spec, cycles, weights, soc_final, shift_cost_g, grid, tag: str = ""):
        sig = repr((spec, [(c.name, c.n_steps, float(np.sum(c.speed_m_s))) for c in cycles], soc_final,
                    float(shift_cost_g), str(grid)))
        if tag:
            sig += "|" + tag
        self.dir = Path(out_dir) / f".screen-{hashlib.sha1(sig.encode()).hexdigest()[:12]}"
        self.dir.mkdir(parents=True, exist_ok=True)
        self.results_path = self.dir / "classes.jsonl"
        self.modes_path = self.dir / "modes.pkl"
        self.space_path = self.dir / "space.pkl"
        self.parts_dir = self.dir / "space-parts"

    @staticmethod
    def _load_pickle(path: Path):
        """The object pickled at ``path``, or None (missing, or torn by an interrupted write)."""
        if not path.exists():
            return None
        try:
            with open(path, "rb") as fh, paused_gc():  # millions of small tuples (see paused_gc)
                return pickle.load(fh)
        except (EOFError, pickle.UnpicklingError):
            return None

    @staticmethod
    def _save_pickle(path: Path, obj) -> None:
        """Pickle ``obj`` to ``path`` atomically (a temporary file, then renamed)."""
        tmp = path.with_suffix(".tmp")
        with open(tmp, "wb") as fh:
            pickle.dump(obj, fh, protocol=pickle.HIGHEST_PROTOCOL)
        tmp.replace(path)

    def load_space(self) -> DesignSpace | None:
        """The design space (its classes) saved by a finished build, or None (none, or of another format)."""
        saved = self._load_pickle(self.space_path)
        if not (isinstance(saved, tuple) and len(saved) == 2 and saved[0] == _SPACE_FORMAT):
            return None
        return saved[1]

    def save_space(self, space: DesignSpace) -> None:
        """Save the finished design space, then drop the chunk files it was built from.

        Parameters
        ----------
        space : DesignSpace
        """
        self._save_pickle(self.space_path, (_SPACE_FORMAT, space))
        if self.parts_dir.exists():
            for part in self.parts_dir.glob("part-*.pkl"):
                part.unlink()
            self.parts_dir.rmdir()

    def _part_path(self, index: int) -> Path:
        return self.parts_dir / f"part-{index:06d}.pkl"

    def load_space_part(self, index: int) -> SpacePart | None:
        """Chunk ``index`` of an interrupted build of the space, or None (none, or of another format).

        Parameters
        ----------
        index : int
            Position in :func:`~hevpg_modes.design.screening.space.space_chunks`.

        Returns
        -------
        SpacePart or None
        """
        saved = self._load_pickle(self._part_path(index))
        return saved[1] if isinstance(saved, tuple) and len(saved) == 2 and saved[0] == _SPACE_FORMAT else None

    def save_space_part(self, index: int, part: SpacePart) -> None:
        """Save chunk ``index`` of the space while it is built (an interrupted build resumes after it).

        Parameters
        ----------
        index : int
        part : SpacePart
        """
        self.parts_dir.mkdir(exist_ok=True)
        self._save_pickle(self._part_path(index), (_SPACE_FORMAT, part))

    def load_modes(self) -> dict | None:
        """The mode summaries saved earlier, or None."""
        return self._load_pickle(self.modes_path)

    def save_modes(self, per_key: dict) -> None:
        """Save the mode summaries (atomically: written to a temporary file, then renamed).

        Parameters
        ----------
        per_key : dict
            Mode kinematics key -> per-step summary of that operating mode
            (what the bound and the followability test read).
        """
        self._save_pickle(self.modes_path, per_key)

    def load_results(self) -> dict:
        """Class id -> DP result of every class evaluated so far (a torn last line is ignored)."""
        out = {}
        if self.results_path.exists():
            for line in self.results_path.read_text().splitlines():
                try:
                    rec = json.loads(line)
                except json.JSONDecodeError:
                    continue
                out[rec["class_id"]] = rec["result"]
        return out

    def append_result(self, cid: str, result: dict) -> None:
        """Append one evaluated class (one JSON line, so an interrupted write tears only the last line).

        Parameters
        ----------
        cid : str
            Design-class id.
        result : dict
            Its DP totals, as :func:`~hevpg_modes.energy.dp.run_dp` reports them.
        """
        with open(self.results_path, "a") as fh:
            fh.write(json.dumps({"class_id": cid, "result": result}) + "\n")
