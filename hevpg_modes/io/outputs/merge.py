"""One ranking of a space screened in parts (``hevpg screen --part I/N --out DIR``, then ``hevpg merge-parts DIR``).

A space too large for one run (the 3-PG two-link spaces: tens of millions
of designs) is screened part by part: part ``I`` of ``N`` holds every
``N``-th layout from the ``I``-th (round robin, so the parts are about
equally large), each part is a whole certified screening of its designs in
``DIR/part-I-of-N/`` (resumable like any other), and the parts can run
one after another or at the same time on other machines.

Why the merge is certified: a part leaves a class unevaluated only when its
bound exceeds the part's ``k``-th best, counted with the DP results of the
parts finished before it (:func:`finished_part_values`).  Those are classes
of the same space, so the whole space's ``k``-th best is at most that value
and a class no part evaluated cannot enter the merged top ``k``: the merged
top ``k`` is the best ``k`` of the union of the evaluated classes.  The same
holds per clutch count for ``--top-per-group``.  The merge re-checks it from
the rows: a row is certified only when its DP value is at most the lowest
bound of every class no part evaluated.  A design class can hold designs of
layouts in two parts; it is one row here (its members joined), and its DP
result is the same in both parts.

What the merged folder keeps (a whole 3-PG CSV would be gigabytes): every
DP-evaluated class and the ``keep`` best-ranked others (the lowest bounds
first), so the report re-checks the certificate from the CSV; every class
is in its part's own ``screen.csv``.  A finished part's ``screen.csv`` may be
gzipped (``gzip DIR/part-*/screen.csv``): the merge reads ``screen.csv.gz``
as well, a 3-PG part's 410 MB CSV in 53 MB.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hevpg_modes.base.data_files import MAX_TABLE_BYTES, parse_json_text, read_text_file
from hevpg_modes.base.json_text import dumps_strict
from hevpg_modes.base.run_control import atomic_write, write_text_atomic
from hevpg_modes.design.objective import OBJECTIVE_COLUMN, STATUS_ORDER
from hevpg_modes.design.screening.references import best_design_has, place
from hevpg_modes.design.screening.result import csv_certificates, mark_certificates, mark_ranks
from hevpg_modes.errors import InputFileError
from hevpg_modes.gears.topology import load_topology
from hevpg_modes.io.outputs.report import MAX_ROWS_EMBEDDED, write_report
from hevpg_modes.io.schemas import stamped

__all__ = ["KEEP_ROWS", "PART_CSV_NAMES", "part_folder_name", "MergedScreen", "merge_parts", "write_merged", "finished_part_values",
           "finished_parts"]

#: Rows of the merged CSV besides the evaluated classes: as many as the report embeds.
KEEP_ROWS = MAX_ROWS_EMBEDDED
#: Rows read from a part's CSV at a time (bounds the memory of the merge).
CHUNK_ROWS = 200_000
#: A part's CSV as ``hevpg screen`` writes it, or gzipped to save disk (pandas reads both unchanged).
PART_CSV_NAMES = ("screen.csv", "screen.csv.gz")
_PART_DIR = re.compile(r"^part-(\d+)-of-(\d+)$")
#: Per clutch count, the lowest bounds of unevaluated classes the merge keeps to re-check the certificates.
_FLOOR_ROWS = 2000
#: Options every part must share (else they are parts of different runs).
_SHARED_KEYS = ("pgs", "max_clutches", "cycles", "weights", "soc_final", "dp_options", "objective")
#: Keys of each part's ``part`` object every part must share.
_PART_KEYS = ("space", "top", "top_per_group", "layouts_of_space")
_TEXT_COLUMNS = {"class_id": str, "design": str, "members": str, "mode_types": str, "status": str,
                 "certificate": str}


def part_folder_name(index: int, count: int) -> str:
    """The folder of part ``index`` of ``count`` inside the run's ``--out``: ``part-03-of-20``.

    Parameters
    ----------
    index, count : int

    Returns
    -------
    str
    """
    return f"part-{index:0{len(str(count))}d}-of-{count}"


@dataclass
class MergedScreen:
    """The merged ranking of the parts found in a folder.

    Attributes
    ----------
    folder : pathlib.Path
    frame : pandas.DataFrame
        The kept rows (every evaluated class, then the best-ranked others), ranked; the columns of ``screen.csv``.
    summary : dict
        The merged ``screen.json`` (schema ``screen``, with ``parts``).
    """

    folder: Path
    frame: pd.DataFrame
    summary: dict

    @property
    def parts(self) -> dict:
        """``count``, ``present``, ``missing``, ``complete`` and what the CSV holds."""
        return dict(self.summary["parts"])


def _part_folders(folder: Path) -> tuple[int, dict[int, Path]]:
    """(N, index -> folder) of the finished and unfinished part folders; one-line errors."""
    if not folder.is_dir():
        raise InputFileError(f"no folder {str(folder)!r}: give the --out folder of hevpg screen --part I/N")
    found: dict[int, Path] = {}
    counts = set()
    for sub in sorted(folder.iterdir()):
        m = _PART_DIR.match(sub.name)
        if m and sub.is_dir():
            found[int(m.group(1))] = sub
            counts.add(int(m.group(2)))
    if not found:
        raise InputFileError(f"{str(folder)!r} has no part folders (part-I-of-N): screen the parts first with "
                             "hevpg screen ... --part I/N --out DIR")
    if len(counts) > 1:
        raise InputFileError(f"{str(folder)!r} holds parts of splits into {sorted(counts)} parts: "
                             "keep one split per folder")
    count = counts.pop()
    bad = sorted(i for i in found if not 1 <= i <= count)
    if bad:
        raise InputFileError(f"{str(folder)!r}: part {bad[0]} of {count} is not a part (1 to {count})")
    return count, found


def finished_parts(folder: str | os.PathLike[str], count: int) -> list[int]:
    """The parts of a split into ``count`` that have finished in ``folder`` (their ``screen.json`` and CSV written).

    Parameters
    ----------
    folder : path-like
        The ``--out`` of ``hevpg screen --part I/N``.
    count : int
        N.

    Returns
    -------
    list of int
        The finished parts' indices, ascending (empty when ``folder`` holds none).
    """
    return sorted(i for i, sub in _part_dirs(Path(folder), count) if _finished_csv(sub) is not None)


def _part_dirs(root: Path, count: int) -> Iterator[tuple[int, Path]]:
    """(I, folder) of each ``part-I-of-count`` folder in ``root`` (none when ``root`` is not a folder)."""
    if not root.is_dir():
        return
    for sub in sorted(root.iterdir()):
        m = _PART_DIR.match(sub.name)
        if m and int(m.group(2)) == count and sub.is_dir():
            yield int(m.group(1)), sub


def finished_part_values(folder: str | os.PathLike[str], index: int, count: int,
                         reference: Mapping[str, Any]) -> tuple[dict[str, float], list[int], list[str]]:
    """The DP results in the top rows of the other finished parts of the same run, for a part's pruning.

    A part screened after others prunes against their results as well
    (``prior`` of :func:`~hevpg_modes.design.screening.run.screen`): the
    whole space's k-th best is at most that of the classes found so far, so
    fewer of its classes need a DP and :func:`merge_parts` still certifies
    the whole space (it re-checks every certificate from the bounds of the
    classes left unevaluated).

    Parameters
    ----------
    folder : path-like
        The ``--out`` of ``hevpg screen --part I/N``.
    index, count : int
        This part: I of N.
    reference : mapping
        What a part of the same run has in its ``screen.json``: ``part``
        (``space``, ``top``, ``top_per_group``, ``layouts_of_space``),
        ``cycles``, ``dp_options`` and ``objective``.

    Returns
    -------
    values : dict
        Class id -> objective value [g] of the ``ok`` rows in those parts' top rows.
    used : list of int
        The parts they come from.
    skipped : list of str
        One line per finished part not used, and why (another run, or an older screen.json without class ids).
    """
    values: dict[str, float] = {}
    used: list[int] = []
    skipped: list[str] = []
    for j, sub in _part_dirs(Path(folder), count):
        if j == index or not (sub / "screen.json").is_file():
            continue
        try:
            summary = _read_summary(sub / "screen.json", j, count)
        except InputFileError as exc:
            skipped.append(f"part {j}: {exc}")
            continue
        differ = [("part." if in_part else "") + key
                  for key, _, _, in_part in _differences(summary, reference, ("cycles", "dp_options", "objective"))]
        rows = summary.get("rows") or []
        if differ:
            skipped.append(f"part {j}: another run ({', '.join(differ)} differ)")
        elif any("class_id" not in r for r in rows):
            skipped.append(f"part {j}: its screen.json has no class ids (written by an older version)")
        else:
            used.append(j)
            for r in rows:
                if r.get("status") == "ok" and r.get(OBJECTIVE_COLUMN) is not None:
                    values[str(r["class_id"])] = float(r[OBJECTIVE_COLUMN])
    return values, used, skipped


def _read_summary(path: Path, index: int, count: int) -> dict:
    text = read_text_file(path, "part summary", InputFileError, MAX_TABLE_BYTES)
    summary = parse_json_text(text, f"part summary {str(path)!r}", InputFileError)
    part = summary.get("part") if isinstance(summary, dict) else None
    if not isinstance(part, dict) or (part.get("index"), part.get("count")) != (index, count):
        raise InputFileError(f"{str(path)!r} is not the screen.json of part {index} of {count} "
                             "(hevpg screen --part writes it)")
    return summary


def _check_same(summaries: Mapping[int, dict]) -> dict:
    """The first part's summary, after checking that every part screened the same space with the same options."""
    first_index = min(summaries)
    first = summaries[first_index]
    for i, s in summaries.items():
        for key, mine, theirs, in_part in _differences(s, first, _SHARED_KEYS)[:1]:
            if in_part:
                raise InputFileError(f"part {i} and part {first_index} differ in {key}: they are parts of "
                                     "different runs (the same command with another --part gives a part)")
            raise InputFileError(f"part {i} and part {first_index} differ in {key} ({mine!r} vs "
                                 f"{theirs!r}): they are parts of different runs")
    return first


def _differences(summary: Mapping[str, Any], other: Mapping[str, Any],
                 keys: Sequence[str]) -> list[tuple[str, Any, Any, bool]]:
    """(key, this value, the other's, in ``part``) of each of ``keys`` and :data:`_PART_KEYS` the two differ in."""
    out = [(key, summary.get(key), other.get(key), False) for key in keys if summary.get(key) != other.get(key)]
    mine, theirs = summary.get("part") or {}, other.get("part") or {}
    return out + [(key, mine.get(key), theirs.get(key), True) for key in _PART_KEYS if mine.get(key) != theirs.get(key)]


def _finished_csv(folder: Path) -> Path | None:
    """A finished part's ``screen.csv``, or its gzipped ``screen.csv.gz`` (a 3-PG part's CSV: 410 MB, 53 MB
    gzipped); None while the part has not written its ``screen.json`` and CSV."""
    if not (folder / "screen.json").is_file():
        return None
    for name in PART_CSV_NAMES:
        if (folder / name).is_file():
            return folder / name
    return None


def _chunks(path: Path) -> Iterator[pd.DataFrame]:
    """A part's CSV in chunks, ``evaluated`` as bool and the text columns as text."""
    try:
        reader = pd.read_csv(path, chunksize=CHUNK_ROWS, dtype=_TEXT_COLUMNS)
        for chunk in reader:
            chunk["evaluated"] = chunk["evaluated"].astype(str) == "True"
            yield chunk
    except (pd.errors.ParserError, KeyError, ValueError, OSError, EOFError) as exc:
        # OSError and EOFError: a damaged or truncated screen.csv.gz.
        raise InputFileError(f"{str(path)!r} is not a screening CSV: {exc}") from None


def _order(frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` in the ranking's order (:func:`~hevpg_modes.design.objective.rank_key`)."""
    value = frame[OBJECTIVE_COLUMN].where(frame[OBJECTIVE_COLUMN].notna(), frame["lower_bound_g"]).fillna(np.inf)
    short = frame["shortfall_s"].where(frame["status"] == "shortfall", 0.0)
    keys = pd.DataFrame({"s": frame["status"].map(STATUS_ORDER), "e": ~frame["evaluated"], "f": short, "v": value,
                         "c": frame["class_id"]})
    return frame.loc[keys.sort_values(["s", "e", "f", "v", "c"], kind="stable").index]


def _one_per_class(frame: pd.DataFrame) -> pd.DataFrame:
    """One row per ``class_id`` (the first, an evaluated one when there is one), members of every part joined."""
    frame = frame.sort_values("evaluated", ascending=False, kind="stable")
    dup = frame["class_id"].duplicated(keep=False)
    if not dup.any():
        return frame
    joined = frame[dup].groupby("class_id", sort=False).agg(members=("members", "; ".join),
                                                            n_members=("n_members", "sum"))
    out = frame.drop_duplicates("class_id", keep="first").set_index("class_id")
    out.loc[joined.index, "members"] = joined["members"]
    out.loc[joined.index, "n_members"] = joined["n_members"]
    return out.reset_index()[frame.columns]


class _Collector:
    """Streams the parts' CSVs: every evaluated row, the best ``keep`` others, every class id and the low bounds."""

    def __init__(self, keep: int, limit: float) -> None:
        self.keep, self.limit = keep, limit
        self.evaluated: list[pd.DataFrame] = []
        self.others: pd.DataFrame | None = None
        self.ids: list[np.ndarray] = []
        self.low: list[pd.DataFrame] = []  # unevaluated ok classes with a bound below the largest placed value
        self.lowest: pd.DataFrame | None = None  # per clutch count, the lowest bounds of unevaluated ok classes
        self.trimmed: dict[int, float] = {}  # clutch count -> every unevaluated ok class not in lowest is above it
        self.columns: list[str] | None = None

    def add(self, chunk: pd.DataFrame) -> None:
        if self.columns is None:
            self.columns = list(chunk.columns)
        elif list(chunk.columns) != self.columns:
            raise InputFileError("the parts' screen.csv files have different columns: they are parts of different runs")
        try:
            self.ids.append(np.array([int(c, 16) for c in chunk["class_id"]], dtype=np.uint64))
        except (TypeError, ValueError):
            raise InputFileError("a part's screen.csv has a class_id that is not the 16 hex digits the screen "
                                 "writes: it was edited or is not a screening CSV") from None
        self.evaluated.append(chunk[chunk["evaluated"]])
        rest = chunk[~chunk["evaluated"]]
        ok = rest[(rest["status"] == "ok") & (rest["lower_bound_g"] < self.limit)]
        self.low.append(ok[["class_id", "lower_bound_g"]])
        self._keep_lowest(rest[rest["status"] == "ok"])
        both = rest if self.others is None else pd.concat([self.others, rest])
        self.others = _order(both).drop_duplicates("class_id").head(self.keep)

    def _keep_lowest(self, ok: pd.DataFrame) -> None:
        """Keep the ``_FLOOR_ROWS`` lowest bounds per clutch count (a class may be evaluated by another part)."""
        both = ok[["class_id", "n_clutches", "lower_bound_g"]].fillna({"lower_bound_g": np.inf})
        if self.lowest is not None:
            both = pd.concat([self.lowest, both])
        kept = []
        for g in sorted(both["n_clutches"].unique()):
            group = both[both["n_clutches"] == g].drop_duplicates("class_id")
            group = group.sort_values(["lower_bound_g", "class_id"], kind="stable")
            if len(group) > _FLOOR_ROWS:
                self.trimmed[int(g)] = min(self.trimmed.get(int(g), np.inf),
                                           float(group["lower_bound_g"].iloc[_FLOOR_ROWS]))
            kept.append(group.head(_FLOOR_ROWS))
        self.lowest = pd.concat(kept) if kept else None

    def floors(self, done: set) -> tuple[float, dict[int, float]]:
        """:func:`~hevpg_modes.design.screening.result.pruned_floors` of the classes no part evaluated."""
        by_count = dict(self.trimmed)
        if self.lowest is not None:
            left = self.lowest[~self.lowest["class_id"].isin(done)]
            lowest = left.groupby("n_clutches")["lower_bound_g"].min()
            for g, lb in zip(lowest.index.tolist(), lowest.tolist()):
                by_count[int(g)] = min(by_count.get(int(g), np.inf), float(lb))
        return min(by_count.values(), default=np.inf), by_count

    def frame(self) -> tuple[pd.DataFrame, int, pd.DataFrame]:
        """(kept rows ranked, distinct classes, the low bounds of classes no part evaluated)."""
        evaluated = _one_per_class(pd.concat(self.evaluated)) if self.evaluated else pd.DataFrame(columns=self.columns)
        done = set(evaluated["class_id"])
        others = self.others if self.others is not None else pd.DataFrame(columns=self.columns)
        others = _one_per_class(others[~others["class_id"].isin(done)])
        kept = _order(pd.concat([evaluated, others], ignore_index=True)).reset_index(drop=True)
        low = pd.concat(self.low) if self.low else pd.DataFrame(columns=["class_id", "lower_bound_g"])
        low = low[~low["class_id"].isin(done)].drop_duplicates("class_id")
        n_classes = int(np.unique(np.concatenate(self.ids)).size) if self.ids else 0
        return kept, n_classes, low


def _rank_columns(frame: pd.DataFrame, top: int, top_per_group: int, floors: tuple[float, dict[int, float]]) -> None:
    """``rank``, ``tie_with_previous``, ``clutch_rank`` and ``certificate`` of the merged ranking (in place).

    The rules of a whole screening (:func:`~hevpg_modes.design.screening.result.mark_ranks` and
    :func:`~hevpg_modes.design.screening.result.mark_certificates`) on the rows as ranked.
    """
    rows = frame[["evaluated", "status", "gap_pct", OBJECTIVE_COLUMN, "n_clutches"]].to_dict("records")
    for row in rows:  # the CSV's empty cells are NaN; the rules read None
        row["gap_pct"] = None if pd.isna(row["gap_pct"]) else row["gap_pct"]
    mark_ranks(rows)
    mark_certificates(rows, top, top_per_group, floors)
    frame["rank"] = [r["rank"] for r in rows]
    frame["tie_with_previous"] = [r["tie_with_previous"] for r in rows]
    frame["clutch_rank"] = pd.array([r["clutch_rank"] for r in rows], dtype="Int64")
    frame["certificate"] = [r["certificate"] for r in rows]


def _rows_as_dicts(frame: pd.DataFrame) -> list[dict]:
    out = []
    for rec in frame.to_dict("records"):
        types = rec["mode_types"] if isinstance(rec["mode_types"], str) else ""
        rec["mode_types"] = [int(t) for t in types.split(",") if t.strip()]
        rec[OBJECTIVE_COLUMN] = None if pd.isna(rec[OBJECTIVE_COLUMN]) else float(rec[OBJECTIVE_COLUMN])
        out.append(rec)
    return out


def _placed(entries: Sequence[tuple[int, dict]], rows: list[dict], low: pd.DataFrame, complete: bool) -> list[dict]:
    """The presets (or ``--rank`` topologies) of the parts, placed in the merged ranking (one entry per name).

    By the rule of a whole screening (:func:`~hevpg_modes.design.screening.references.place`), with the
    undetermined classes counted over every part (``low``).
    """
    by_name: dict[str, dict] = {}
    for _, e in entries:
        have = by_name.get(e["name"])
        if have is None or (e.get("in_space") and not have.get("in_space")):
            by_name[e["name"]] = dict(e)
    row_of: dict[str, dict] = {}
    for r in rows:  # a class's row under its design and every member (a part may name it by another member)
        for name in [r["design"], *str(r["members"]).split("; ")]:
            row_of.setdefault(name, r)
    out = []
    for e in by_name.values():
        value = e.get(OBJECTIVE_COLUMN)
        in_space = bool(e.get("in_space"))
        row = row_of.get(str(e.get("design"))) if in_space else None
        undetermined = int((low["lower_bound_g"] < value).sum()) if value is not None else None
        # A part may hold its class unevaluated and beyond the kept rows (the --keep best bounds): no row,
        # and it is placed by its own total among the evaluated classes.
        rank, rank_upper, undetermined = place(row, value, e["status"], rows, undetermined, in_space=in_space)
        e.update(rank=rank, rank_upper=rank_upper, undetermined_classes=undetermined,
                 rank_certified=bool(complete and rank is not None and value is not None and undetermined == 0))
        if not in_space:
            e.setdefault("note", "its class is in none of the parts merged")
        elif rank is None:
            e["note"] = ("its class is in the space but neither evaluated nor among the kept rows, "
                         "and it does not follow the cycle: no rank")
        out.append(e)
    return out


def _top_rows(frame: pd.DataFrame, summaries: Mapping[int, dict], k: int) -> list[dict]:
    """The merged top ``k`` rows as in ``screen.json``: each one a part's JSON row (it is in that part's top)."""
    by_design: dict[str, dict] = {}
    for i in sorted(summaries):
        for row in summaries[i]["rows"]:
            by_design.setdefault(row["design"], row)
            for m in row.get("members") or ():
                by_design.setdefault(m, row)
    out = []
    for rec in frame.head(k).to_dict("records"):
        members = [m for m in str(rec["members"]).split("; ") if m]
        row = next((by_design[d] for d in [rec["design"], *members] if d in by_design), None)
        if row is None:
            raise InputFileError(f"merged top row {rec['rank']} ({rec['design']}) is in no part's top rows: "
                                 "the parts were screened with another --top (screen them again)")
        row = dict(row, rank=int(rec["rank"]), certificate=rec["certificate"], members=members,
                   tie_with_previous=bool(rec["tie_with_previous"]))
        out.append(row)
    return out


def merge_parts(folder: str | os.PathLike[str], keep: int = KEEP_ROWS,
                log: Callable[[str], object] | None = None) -> MergedScreen:
    """Merge the finished parts in ``folder`` into one certified ranking.

    Parameters
    ----------
    folder : path-like
        The ``--out`` of ``hevpg screen --part I/N`` (it holds ``part-I-of-N/``).
    keep : int
        Rows of the merged CSV besides the evaluated classes (the best-ranked others).
    log : callable, optional
        Called with one line per part read (``hevpg merge-parts`` writes them to stderr).

    Returns
    -------
    MergedScreen
        Its ``summary["parts"]`` says which parts were found finished and which are missing;
        the certificate covers the whole space only when none is.

    Raises
    ------
    InputFileError
        No parts, parts of different runs, or a part's files unreadable.
    """
    root = Path(folder)
    count, found = _part_folders(root)
    csvs = {i: csv for i, p in found.items() if (csv := _finished_csv(p)) is not None}
    finished = {i: found[i] for i in csvs}
    if not finished:
        raise InputFileError(f"{str(root)!r}: no part has finished yet (none has screen.json and screen.csv)")
    summaries = {i: _read_summary(p / "screen.json", i, count) for i, p in finished.items()}
    first = _check_same(summaries)
    spec_part = first["part"]
    placed = [(i, e) for i, s in summaries.items() for e in s.get("presets") or []]
    ranked = [(i, e) for i, s in summaries.items() for e in s.get("ranked") or []]
    values = [e.get(OBJECTIVE_COLUMN) for _, e in placed + ranked if e.get(OBJECTIVE_COLUMN) is not None]
    collector = _Collector(keep, max(values) if values else -np.inf)
    for n, i in enumerate(sorted(finished), 1):
        n_rows = 0
        for chunk in _chunks(csvs[i]):
            collector.add(chunk)
            n_rows += len(chunk)
        if log is not None:
            log(f"merge: part {i} of {count} read ({n_rows:,} classes; {n} of {len(finished)} finished parts)")
    frame, n_classes, low = collector.frame()
    top, top_per_group = int(spec_part["top"]), int(spec_part["top_per_group"])
    _rank_columns(frame, top, top_per_group, collector.floors(set(frame.loc[frame["evaluated"], "class_id"])))
    missing = [i for i in range(1, count + 1) if i not in finished]
    complete = not missing
    rows = _top_rows(frame, summaries, top)
    dicts = _rows_as_dicts(frame)
    presets = _placed(placed, dicts, low, complete)
    ranked_out = [dict(e, **best_design_has(dicts, e)) for e in _placed(ranked, dicts, low, complete)]
    best_per = [{"n_clutches": int(r["n_clutches"]), "clutch_rank": int(r["clutch_rank"]), "rank": int(r["rank"]),
                 "design": r["design"], "total_fuel_g": r["total_fuel_g"], OBJECTIVE_COLUMN: r[OBJECTIVE_COLUMN]}
                for r in dicts if r.get("certificate") in ("top", "clutches") and r["clutch_rank"] <= top_per_group]
    summary: dict[str, Any] = {key: first.get(key) for key in ("pgs", "max_clutches", "cycles")}
    summary.update(
        designs=sum(int(s["designs"]) for s in summaries.values()), design_classes=n_classes,
        distinct_modes=sum(int(s["distinct_modes"]) for s in summaries.values()),
        dp_runs=sum(int(s["dp_runs"]) for s in summaries.values()),
        runtime_s=float(sum(float(s["runtime_s"]) for s in summaries.values())), rows=rows,
        dp_options=first.get("dp_options"), objective=first.get("objective"), weights=first.get("weights"),
        soc_final=first.get("soc_final"), presets=presets, fewer=first.get("fewer"))
    if ranked_out:
        summary["ranked"] = ranked_out
    if top_per_group:
        summary["best_per_clutches"] = sorted(best_per, key=lambda e: (e["n_clutches"], e["clutch_rank"]))
    summary["parts"] = {
        "count": count, "present": sorted(finished), "missing": missing, "complete": complete,
        "unfinished": sorted(set(found) - set(finished)), "space": spec_part["space"],
        "layouts_of_space": spec_part.get("layouts_of_space"), "top": top, "top_per_group": top_per_group,
        "csv_rows": "every DP-evaluated class and the best-ranked others", "csv_other_rows": int(keep),
        "distinct_modes_note": "distinct_modes is summed over the parts (a mode of two parts counts twice)"}
    return MergedScreen(root, frame, summary)


def write_merged(merged: MergedScreen, plots: bool = True) -> list[Path]:
    """Write the merged ``screen.csv``, ``screen.json``, ``top/screen-NN.yaml``, diagrams and ``report.html``.

    Parameters
    ----------
    merged : MergedScreen
    plots : bool
        Also the lever diagrams of the top rows and ``best_by_count.png``.

    Returns
    -------
    list of pathlib.Path
    """
    folder = merged.folder
    path = folder / "screen.csv"
    with atomic_write(path, newline="") as fh:
        merged.frame.assign(certificate=csv_certificates(merged.frame["certificate"])).to_csv(fh, index=False)
    written = [path, write_text_atomic(folder / "screen.json",
                                       dumps_strict(stamped("screen", merged.summary), indent=1))]
    if plots:
        from hevpg_modes.io.plots.lever import write_lever_diagram  # lazy: matplotlib only when plots are asked for
    for i, row in enumerate(merged.summary["rows"]):
        if row.get("status") == "infeasible" or not row.get("topology"):
            continue
        stem = f"screen-{i + 1:02d}"
        topology = load_topology(dict(row["topology"], name=stem))
        target = folder / "top" / f"{stem}.yaml"
        target.parent.mkdir(exist_ok=True)
        written.append(write_text_atomic(target, topology.to_yaml()))
        if plots:
            written += write_lever_diagram(topology, folder / "diagrams", stem=stem)
    written.append(write_report(folder, plots=plots))
    return written
