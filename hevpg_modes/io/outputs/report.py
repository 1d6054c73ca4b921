"""The report of a screening folder (``report.html``): one self-contained page built from the folder's files.

:func:`write_report` reads only what ``hevpg screen --out DIR`` left in ``DIR``
(``screen.csv`` and ``screen.json``, or ``sizing.csv`` and ``sizing.json``;
optionally the plots, ``diagrams/<stem>.svg|png`` and ``dp/<stem>/*.png``), so
the report can be rebuilt at any time (``hevpg report DIR``).  The page needs
no network: its style and script are inline, its figures are data URIs, and
the rows are one JSON block the script turns into two sortable, filterable
tables (every text put into the page is escaped).

Opened with ``#selftest`` (or ``#selftest=TERM``) at the end of its address,
the page's script sorts the class table by fuel, filters it by ``TERM``
(default ``shortfall``), expands the first top row, and writes what it saw
and every script error into ``<pre id="selftest">`` (the browser test reads it).
"""

from __future__ import annotations

import base64
import html
import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hevpg_modes.base.data_files import MAX_TABLE_BYTES, parse_json_text, read_csv_file, read_text_file
from hevpg_modes.base.run_control import write_text_atomic
from hevpg_modes.design.screening.references import rank_text
from hevpg_modes.errors import InputFileError
from hevpg_modes.gears.mode_types import MODE_TYPE_NAMES
from hevpg_modes.io.outputs._report_page import COLUMNS, ERROR_CAPTURE, OPTION_LABELS, PAGE_SCRIPT, PAGE_STYLE

__all__ = ["REPORT_NAME", "BEST_PLOT_NAME", "ScreenFolder", "read_screen_folder", "diagram_stem", "links_count",
           "certificate", "best_per_count", "write_report"]

#: The report's file name in the screening folder.
REPORT_NAME = "report.html"
#: The figure :func:`write_report` draws into the folder (best per clutch/link/gear count).
BEST_PLOT_NAME = "best_by_count.png"
#: The two kinds of screening folder: (name of the CSV and JSON files, prefix of the top-design files).
FOLDER_KINDS = (("screen", "screen"), ("sizing", "size"))
#: The relative tolerance of the branch and bound's pruning test (``design/screening/branch.py``):
#: a class is pruned when its bound exceeds the k-th best by more than this.
PRUNE_RTOL = 1e-9
#: Most rows the page shows at once per table (the rest are reached by sorting or filtering).
MAX_ROWS_SHOWN = 2000
#: Size limit of the screening CSV the report reads back [bytes]: the library's own output
#: (a 2-PG one-link four-clutch space writes ~70 MB), not a user's input.
MAX_RESULT_CSV_BYTES = 1_073_741_824
#: At most this many rows of the all-classes table go into the page (the best by rank); the
#: rest stay in the CSV, and the page says so (a browser holds a 100 MB page badly).
MAX_ROWS_EMBEDDED = 50_000
#: Most members of a class listed in its expanded row.
MAX_MEMBERS_LISTED = 12
#: The figures the screen writes, shown in this order when present, with their captions.
KNOWN_PLOTS = (
    (BEST_PLOT_NAME, "Best ranked value per clutch (link, gear) count; filled: certified, hollow: best evaluated, "
                     "its bar down to the lowest bound of that count's pruned classes."),
    ("pareto.png", "Best evaluated design per clutch count, one line per effective gear count."),
    ("top_fuel.png", "Fuel of the top designs."),
    ("sizing_pareto.png", "Sizing: fuel of the evaluated designs against cost, vehicle mass and clutches."),
)
_NUMERIC = ("rank", "n_members", "n_pgs_effective", "idle_gears", "n_clutches", "total_fuel_g", "objective_g",
            "lower_bound_g", "gap_pct", "shortfall_s", "max_shortfall_nm", "missed_wheel_energy_kj",
            "saving_vs_presets_pct", "saving_vs_fewer_pct", "variant", "final_drive", "mg1_scale", "mg2_scale",
            "engine_scale", "vehicle_mass_kg", "powertrain_mass_kg", "cost_usd", "accel_0_100_s")
_BOOLEAN = ("evaluated", "tie_with_previous", "requirements_met")
_REQUIRED = ("rank", "design", "status", "evaluated", "objective_g", "total_fuel_g", "lower_bound_g", "n_clutches")


@dataclass
class ScreenFolder:
    """What a screening folder holds, read back from its files.

    Attributes
    ----------
    folder : pathlib.Path
    kind : str
        ``"screen"`` or ``"sizing"`` (the stem of its CSV and JSON files).
    top_prefix : str
        Prefix of its top-design files ``top/<prefix>-NN.yaml``.
    frame : pandas.DataFrame
        The CSV: one row per design class (per variant and class for sizing), ranked;
        numbers as floats (NaN: empty), flags as bools (None: empty).
    summary : dict
        The JSON: options, counts and the top rows with their details.
    """

    folder: Path
    kind: str
    top_prefix: str
    frame: pd.DataFrame
    summary: dict

    @property
    def top_rows(self) -> list[dict]:
        """The JSON's top rows (the ``--top`` rows of the run)."""
        return list(self.summary.get("rows") or [])


def _files_of(folder: Path) -> tuple[str, str]:
    """The kind and top prefix of ``folder``; a one-line error naming what is missing."""
    for stem, prefix in FOLDER_KINDS:
        have = [(folder / f"{stem}.{ext}").is_file() for ext in ("csv", "json")]
        if all(have):
            return stem, prefix
        if any(have):
            missing = f"{stem}.json" if have[0] else f"{stem}.csv"
            raise InputFileError(f"{str(folder)!r} has {stem}.{'csv' if have[0] else 'json'} but no {missing}: "
                                 f"it is not a whole screening output (run hevpg screen --out again)")
    raise InputFileError(f"{str(folder)!r} is not a screening output folder: it has no screen.csv and screen.json "
                         f"(nor sizing.csv and sizing.json); give the --out folder of hevpg screen")


def _typed(frame: pd.DataFrame, where: str) -> pd.DataFrame:
    """The CSV's text cells as numbers and flags (empty -> NaN / None); a bad cell names its column."""
    frame = frame.copy()
    for col in _NUMERIC:
        if col in frame:
            values = pd.to_numeric(frame[col].replace("", np.nan), errors="coerce")
            bad = values.isna() & (frame[col] != "")
            if bad.any():
                raise InputFileError(f"{where}: column {col!r} holds {frame[col][bad].iloc[0]!r}, not a number")
            frame[col] = values.astype(float)
    for col in _BOOLEAN:
        if col in frame:
            frame[col] = frame[col].map({"True": True, "False": False, "": None})
    return frame


def read_screen_folder(out_dir: str | os.PathLike[str]) -> ScreenFolder:
    """Read the CSV and JSON of a screening (or sizing) folder.

    Parameters
    ----------
    out_dir : path-like
        The ``--out`` folder of ``hevpg screen``.

    Returns
    -------
    ScreenFolder

    Raises
    ------
    InputFileError
        No such folder, not a screening folder (the message names the missing
        file), a file that is not valid CSV or JSON, or a CSV without a
        column the report needs.
    """
    folder = Path(out_dir)
    if not folder.is_dir():
        raise InputFileError(f"no folder {str(folder)!r}: give the --out folder of hevpg screen")
    kind, prefix = _files_of(folder)
    csv_path, json_path = folder / f"{kind}.csv", folder / f"{kind}.json"
    frame = read_csv_file(csv_path, f"{kind} file", InputFileError, max_bytes=MAX_RESULT_CSV_BYTES)
    missing = [c for c in _REQUIRED if c not in frame]
    if missing:
        raise InputFileError(f"{str(csv_path)!r} has no column {', '.join(missing)}: it is not a screening CSV")
    text = read_text_file(json_path, f"{kind} file", InputFileError, MAX_TABLE_BYTES)
    summary = parse_json_text(text, f"{kind} file {str(json_path)!r}", InputFileError)
    if not isinstance(summary, dict) or not isinstance(summary.get("rows"), list):
        raise InputFileError(f"{str(json_path)!r} has no list 'rows': it is not a screening JSON")
    frame = _typed(frame, repr(str(csv_path)))
    return ScreenFolder(folder, kind, prefix, frame.sort_values("rank", kind="stable").reset_index(drop=True), summary)


def diagram_stem(row: Mapping[str, Any]) -> str:
    """The file stem of a ranked row's design files: ``screen-NN`` (``size-NN`` for a sizing row).

    The rule: the prefix of the kind of run (``size`` when the row has a
    ``variant`` field, as every sizing row has; ``screen`` otherwise), a
    hyphen, and the row's rank zero-padded to two digits, so the stem of rank
    1 is ``screen-01`` and of rank 123 ``screen-123``.  It is the stem of the
    row's topology file ``top/<stem>.yaml``; the report looks for the lever
    diagram at ``diagrams/<stem>.svg`` (else ``.png``) and for DP plots at
    ``dp/<stem>/*.png`` (what ``hevpg dp --topology top/<stem>.yaml --out
    dp/<stem>`` writes).

    Parameters
    ----------
    row : mapping
        A ranked row: a ``ScreenResult``/``SizingResult`` row or a CSV row, with ``rank``.

    Returns
    -------
    str
    """
    prefix = "size" if "variant" in row else "screen"
    return f"{prefix}-{int(row['rank']):02d}"


def links_count(design: str) -> int:
    """Permanent links of a design, read from its name (``... links=S1-S2,R1-C2 | clutches``).

    Parameters
    ----------
    design : str

    Returns
    -------
    int
    """
    layout = design.split(" | ", 1)[0]
    for part in layout.split():
        if part.startswith("links="):
            return len([x for x in part[len("links="):].split(",") if x])
    return 0


def _with_links(frame: pd.DataFrame) -> pd.DataFrame:
    """The frame with a column ``links`` (:func:`links_count` of each design) when it has none."""
    return frame if "links" in frame else frame.assign(links=[links_count(str(d)) for d in frame["design"]])


def _num(value: Any) -> float | None:
    return None if value is None or (isinstance(value, float) and math.isnan(value)) else float(value)


def certificate(screen: ScreenFolder) -> dict:
    """Whether the folder's top rows are certified, re-checked from its CSV.

    The top ``ok`` rows are certified when each was DP-evaluated and every
    ``ok`` class that was not has a lower bound above the last of them (the
    branch and bound's pruning test): no pruned class can beat a top row.

    A part that pruned against other parts' results (``prior_parts``) cannot
    certify its own top beyond those results: it says so (``certified`` None)
    and leaves the whole space to ``hevpg merge-parts``.

    Parameters
    ----------
    screen : ScreenFolder

    Returns
    -------
    dict
        ``classes`` (CSV rows), ``evaluated`` (rows with a DP), ``dp_runs``,
        ``top_rows``, ``top_ok_rows``, ``best`` (rank 1: ``design``,
        ``objective_g``, ``total_fuel_g``, ``lower_bound_g``, ``gap_pct``; None
        when no row is ``ok``), ``last_top_objective_g`` [g],
        ``lowest_pruned_bound_g`` [g] (None: no pruned ``ok`` class),
        ``margin_pct`` (how far that bound is above the last top row [%]),
        ``certified`` (True, False, or None when nothing can be checked) and
        ``why`` (one sentence).
    """
    out = _certificate(screen)
    this_part = screen.summary.get("part")
    if out["certified"] is False and isinstance(this_part, dict) and this_part.get("prior_parts"):
        n_cert = int((screen.frame["certificate"] == "top").sum())
        out.update(certified=None, why=f"this part pruned against the results of {len(this_part['prior_parts'])} "
                                       f"other part(s), so only its first {n_cert} row(s) are certified here; "
                                       "hevpg merge-parts certifies the whole space")
    return out


def _certificate(screen: ScreenFolder) -> dict:
    """:func:`certificate` of a folder ranked on its own."""
    f = screen.frame
    k = len(screen.top_rows)
    ok = f[f["status"] == "ok"]
    top_ok = ok[ok["rank"] <= k]
    out: dict[str, Any] = {"classes": len(f), "evaluated": int(f["evaluated"].fillna(False).astype(bool).sum()),
                           "dp_runs": screen.summary.get("dp_runs"), "top_rows": k, "top_ok_rows": len(top_ok),
                           "best": None, "last_top_objective_g": None, "lowest_pruned_bound_g": None,
                           "margin_pct": None}
    if top_ok.empty:
        return {**out, "certified": None, "why": "no design follows every cycle and meets the SoC condition: "
                                                 "there is no ranking to certify"}
    best = top_ok.iloc[0]
    out["best"] = {"design": str(best["design"]), **{c: _num(best.get(c)) for c in
                                                     ("objective_g", "total_fuel_g", "lower_bound_g", "gap_pct")}}
    parts = screen.summary.get("parts")
    if isinstance(parts, dict) and parts.get("missing"):
        missing = parts["missing"]
        return {**out, "certified": None, "why": f"merged from {len(parts.get('present') or [])} of "
                                                 f"{parts.get('count')} parts ({len(missing)} missing, the first "
                                                 f"{missing[0]}): the top is certified for those parts only"}
    listed = screen.summary.get("design_classes")
    # A merged folder's CSV lists the evaluated classes and the lowest-bound others: enough to re-check.
    if isinstance(listed, int) and listed > len(f) and not isinstance(parts, dict):
        return {**out, "certified": None, "why": f"the CSV lists {len(f)} of {listed} rows (only the evaluated and "
                                                 "rejected ones of a large sizing run): the bounds of the pruned rows "
                                                 "are not in the files, so the certificate cannot be re-checked"}
    if not top_ok["evaluated"].astype(bool).all():
        return {**out, "certified": False, "why": "a top row was not DP-evaluated (the run stopped early?)"}
    last = float(top_ok["objective_g"].max())
    pruned = ok[(ok["rank"] > k) & ~ok["evaluated"].astype(bool)]["lower_bound_g"].dropna()
    out["last_top_objective_g"] = last
    if pruned.empty:
        return {**out, "certified": True, "why": "every ok class was DP-evaluated"}
    lowest = float(pruned.min())
    out["lowest_pruned_bound_g"] = lowest
    out["margin_pct"] = 100.0 * (lowest - last) / last if last else None
    if lowest > last * (1 + PRUNE_RTOL) + 1e-9:
        why = (f"every class that was not DP-evaluated has a lower bound of at least {lowest:.2f} g, above the "
               f"last of the {len(top_ok)} top ok rows ({last:.2f} g): none can enter the top")
        return {**out, "certified": True, "why": why}
    return {**out, "certified": False, "why": f"a class that was not DP-evaluated has a lower bound of {lowest:.2f} g, "
                                              f"not above the last top row's {last:.2f} g"}


def best_per_count(frame: pd.DataFrame, column: str) -> pd.DataFrame:
    """The best ranked value of each value of ``column`` (clutch, link or gear count), and whether it is certified.

    Parameters
    ----------
    frame : pandas.DataFrame
        The folder's typed CSV (:attr:`ScreenFolder.frame`), with ``column``.
    column : str

    Returns
    -------
    pandas.DataFrame
        Columns ``count``, ``best_g`` [g] (best evaluated ``ok`` row),
        ``design``, ``lowest_bound_g`` [g] (lowest bound of the count's
        unevaluated ``ok`` rows; NaN if none) and ``certified`` (that bound is
        above the best, or there is none); counts without an evaluated ``ok``
        row are left out.
    """
    ok = frame[frame["status"] == "ok"]
    recs = []
    for _, group in ok.groupby(column):
        done = group[group["evaluated"].astype(bool)]
        if done.empty:
            continue
        best = done.sort_values("objective_g", kind="stable").iloc[0]
        bounds = group[~group["evaluated"].astype(bool)]["lower_bound_g"].dropna()
        lowest = float(bounds.min()) if len(bounds) else math.nan
        value = float(best["objective_g"])
        recs.append({"count": int(group[column].iloc[0]), "best_g": value, "design": best["design"], "lowest_bound_g": lowest,
                     "certified": bool(math.isnan(lowest) or lowest > value * (1 + PRUNE_RTOL) + 1e-9)})
    return pd.DataFrame(recs, columns=["count", "best_g", "design", "lowest_bound_g", "certified"])


def _accel_times(screen: ScreenFolder) -> dict[int, float]:
    """Rank -> 0-100 km/h time [s]: a CSV column ``accel_0_100_s``, else the top rows' requirement checks."""
    f = screen.frame
    if "accel_0_100_s" in f:
        return {int(r): float(v) for r, v in zip(f["rank"], f["accel_0_100_s"]) if not math.isnan(v)}
    times = {}
    for row in screen.top_rows:
        for check in row.get("requirement_checks") or []:
            if str(check.get("requirement", "")).startswith("accel_0_100_s") and _num(check.get("value")) is not None:
                times[int(row["rank"])] = float(check["value"])
    return times


def _value_label(summary: Mapping) -> str:
    minimised = (summary.get("objective") or {}).get("minimised") or "fuel"
    return f"best {minimised} [g]" if len(minimised) < 40 else "best ranked value [g]"


def _draw_best_plot(screen: ScreenFolder) -> Path | None:
    """The best-per-count figure, drawn into the folder (None: no evaluated ``ok`` row)."""
    from hevpg_modes.io.plots.screen_plots import plot_best_by_count  # lazy: matplotlib is imported only when a plot is asked for
    f = _with_links(screen.frame)
    panels = [("clutches", best_per_count(f, "n_clutches"))]
    for column, label in (("links", "permanent links"), ("n_pgs_effective", "gears (effective)")):
        if column in f and f.loc[f["status"] == "ok", column].nunique() > 1:
            panels.append((label, best_per_count(f, column)))
    if panels[0][1].empty:
        return None
    times = _accel_times(screen)
    value = dict(zip(f["rank"].astype(int), f["objective_g"]))
    perf = pd.DataFrame([{"accel_0_100_s": t, "value_g": value[r]} for r, t in sorted(times.items())
                         if r in value and not math.isnan(value[r])], columns=["accel_0_100_s", "value_g"])
    return plot_best_by_count(panels, screen.folder / BEST_PLOT_NAME, perf if len(perf) else None,
                              value_label=_value_label(screen.summary))


def _data_uri(path: Path) -> str:
    kind = "image/svg+xml" if path.suffix.lower() == ".svg" else "image/png"
    return f"data:{kind};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _design_images(folder: Path, stems: set[str]) -> dict[str, list[dict]]:
    """Stem -> its lever diagram and DP plots, as data URIs (only the stems that have files)."""
    images: dict[str, list[dict]] = {}
    diagrams, dp = folder / "diagrams", folder / "dp"
    # Each folder listed once: a large run has tens of thousands of stems and files for a few.
    names = {p.name for p in diagrams.iterdir()} if diagrams.is_dir() else set()
    dp_stems = {p.name for p in dp.iterdir() if p.is_dir()} if dp.is_dir() else set()
    for stem in sorted(stems & ({n.rsplit(".", 1)[0] for n in names} | dp_stems)):
        found = []
        for ext in ("svg", "png"):
            if f"{stem}.{ext}" in names:
                found.append({"title": "lever diagram", "src": _data_uri(diagrams / f"{stem}.{ext}")})
                break
        if stem in dp_stems:
            found += [{"title": f"DP: {p.stem}", "src": _data_uri(p)} for p in sorted((dp / stem).glob("*.png"))]
        if found:
            images[stem] = found
    return images


_TEXT_NONE = "-"
#: How a flag column shows (true, false); the others show yes / no.
_FLAG_TEXT = {"tie_with_previous": ("=", None)}


def _columns(frame: pd.DataFrame, cycles: list) -> list[dict]:
    """The columns the frame has, the per-cycle fuels after the weighted fuel when there are several cycles."""
    cols = []
    same = "objective_g" in frame and np.allclose(frame["objective_g"].fillna(-1), frame["total_fuel_g"].fillna(-1))
    for key, label, digits, title in COLUMNS:
        if key not in frame or (key == "objective_g" and same):
            continue
        cols.append({"key": key, "label": label, "digits": digits, "title": title})
        if key == "total_fuel_g" and len(cycles) > 1:
            cols += [{"key": f"fuel_g_{c}", "label": f"fuel {c} [g]", "digits": 2, "title": f"minimum fuel on {c}"}
                     for c in cycles if f"fuel_g_{c}" in frame]
    return cols


def _cell(value: Any, column: Mapping[str, Any]) -> Any:
    """A JSON cell: a number, a text, ``yes``/``no`` for a flag, None for empty."""
    digits = column["digits"]
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return None
    if isinstance(value, (bool, np.bool_)):
        return _FLAG_TEXT.get(column["key"], ("yes", "no"))[0 if value else 1]
    if digits is not None:
        try:
            return float(value)
        except (TypeError, ValueError):
            return str(value)
    return str(value)


def _mode_ids(types: Any) -> list[int]:
    """The mode type ids of a CSV cell ``"1,3,9"``."""
    return [int(part) for part in str(types or "").split(",") if part.strip().isdigit()]


def _table(screen: ScreenFolder, frame: pd.DataFrame, extra: list[dict] | None = None) -> dict:
    """The JSON of one table: columns, and per row its cells, stem, members, mode type ids and seconds per type.

    A row carries its members only when they are more than its design (``m``, at most
    :data:`MAX_MEMBERS_LISTED`; ``mn`` their count), and the seconds per mode type only
    for a top row (``s``): the class table of a large run stays about the size of its CSV.
    """
    cycles = list(screen.summary.get("cycles") or [])
    frame = _with_links(frame)
    cols = _columns(frame, cycles) + list(extra or [])
    details = {int(r["rank"]): r for r in screen.top_rows if "rank" in r}
    rows = []
    for rec in frame.to_dict(orient="records"):
        rank = int(rec["rank"])
        top = details.get(rank, {})
        row: dict[str, Any] = {"v": [_cell(rec.get(c["key"], top.get(c["key"])), c) for c in cols],
                               "k": diagram_stem({"rank": rank, **({"variant": 0} if screen.kind == "sizing" else {})}),
                               "t": _mode_ids(rec.get("mode_types"))}
        members = [m for m in str(rec.get("members", "")).split("; ") if m]
        if members != [rec["design"]]:
            row.update(m=members[:MAX_MEMBERS_LISTED], mn=len(members))
        if top.get("time_per_mode_type_s"):
            row["s"] = {str(k): v for k, v in top["time_per_mode_type_s"].items()}
        rows.append(row)
    return {"columns": cols, "rows": rows}


def _requirement_columns(screen: ScreenFolder) -> tuple[pd.DataFrame, list[dict]]:
    """The top rows of the CSV, with one column per requirement checked (the value, with its unit)."""
    top = screen.frame[screen.frame["rank"] <= len(screen.top_rows)].copy()
    texts: dict[str, str] = {}
    values: dict[str, dict[int, float | None]] = {}
    for row in screen.top_rows:
        for check in row.get("requirement_checks") or []:
            text = str(check.get("requirement"))
            texts.setdefault(text, str(check.get("unit", "")))
            values.setdefault(text, {})[int(row["rank"])] = _num(check.get("value"))
    extra = []
    for n, (text, unit) in enumerate(texts.items()):
        key = f"requirement_{n}"
        top[key] = [values[text].get(int(r)) for r in top["rank"]]
        extra.append({"key": key, "label": f"{text} [{unit}]", "digits": 2, "title": f"the design's figure for {text}"})
    return top, extra


def _text(value: Any) -> str:
    """A value as escaped page text (lists joined, None as '-', floats short)."""
    if value is None:
        return _TEXT_NONE
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.2f}" if abs(value) >= 1 else f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return html.escape(", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)) or _TEXT_NONE
    return html.escape(str(value))


def _key_values(pairs: list[tuple[str, Any]]) -> str:
    rows = "".join(f"<tr><th>{html.escape(k)}</th><td>{_text(v)}</td></tr>" for k, v in pairs)
    return f'<table class="kv">{rows}</table>'


def _options_section(summary: Mapping) -> str:
    top = [(key, summary[key]) for key in ("pgs", "max_clutches", "cycles", "weights", "require") if key in summary]
    dp = list((summary.get("dp_options") or {}).items())
    objective = [(k, v) for k, v in (summary.get("objective") or {}).items() if k != "weights"]
    counts = [(key, len(summary[key]) if isinstance(summary[key], list) else summary[key])
              for key in ("variants", "designs", "design_classes", "distinct_modes", "dp_runs", "pruned", "rejected",
                          "followable", "runtime_s") if key in summary]
    parts = []
    for title, pairs in (("space", top), ("what is ranked", objective), ("DP options", dp), ("counts", counts)):
        if pairs:
            parts.append(f"<div><h3>{title}</h3>{_key_values([(OPTION_LABELS.get(k, k), v) for k, v in pairs])}</div>")
    return f'<section id="options"><h2>Run options</h2><div class="cols">{"".join(parts)}</div></section>'


def _certificate_section(cert: dict) -> str:
    verdict = {True: ("yes", "ok"), False: ("no", "no"), None: ("cannot be checked", "none")}[cert["certified"]]
    best = cert["best"] or {}
    pairs = [("certified top rows", verdict[0]), ("why", cert["why"]), ("classes in the CSV", cert["classes"]),
             ("classes DP-evaluated", cert["evaluated"]), ("DP runs", cert["dp_runs"]),
             ("top rows (--top)", cert["top_rows"]), ("top rows that are ok", cert["top_ok_rows"]),
             ("best design", best.get("design")), ("best ranked value [g]", best.get("objective_g")),
             ("best fuel, weighted [g]", best.get("total_fuel_g")),
             ("its lower bound [g]", best.get("lower_bound_g")), ("its DP gap [%]", best.get("gap_pct")),
             ("last top row's ranked value [g]", cert["last_top_objective_g"]),
             ("lowest bound of a pruned class [g]", cert["lowest_pruned_bound_g"]),
             ("margin of that bound over the last top row [%]", cert["margin_pct"])]
    return (f'<section id="certificate"><h2>Certificate</h2><p class="verdict {verdict[1]}">Top rows certified: '
            f'{html.escape(verdict[0])}</p>{_key_values(pairs)}</section>')


def _references_section(summary: Mapping) -> str:
    refs = list(summary.get("presets") or []) + list(summary.get("ranked") or [])
    if not refs and not summary.get("fewer"):
        return ""
    body = ""
    for p in refs:
        value = p.get("objective_g", p.get("total_fuel_g"))
        if not p.get("in_space"):
            where = "not in this space" + (f": {p['note']}" if p.get("note") else "")
        else:
            where = rank_text(p)
        body += (f"<tr><td>{_text(p.get('name'))}</td><td class=num>{_text(value)}</td><td>{_text(p.get('status'))}"
                 f"</td><td>{_text(where)}</td></tr>")
    fewer = summary.get("fewer")
    if fewer:
        body += (f"<tr><td>best with {_text(fewer.get('pgs'))} PG(s): {_text(fewer.get('design'))}</td><td class=num>"
                 f"{_text(fewer.get('total_fuel_g'))}</td><td>ok</td><td>other run</td></tr>")
    return ('<section id="references"><h2>References</h2><table class="kv"><tr><th>topology</th><th>ranked value '
            f'[g]</th><th>status</th><th>rank in this space</th></tr>{body}</table></section>')


def _plots_section(folder: Path) -> str:
    figures = [f'<figure><img alt="{html.escape(name)}" src="{_data_uri(folder / name)}"><figcaption>'
               f'{html.escape(name)}: {html.escape(caption)}</figcaption></figure>'
               for name, caption in KNOWN_PLOTS if (folder / name).is_file()]
    return (f'<section id="plots"><h2>Plots</h2><div class="cols">{"".join(figures) or "<p>No plots in the folder.</p>"}'
            '</div></section>')


def _table_section(name: str, title: str, note: str) -> str:
    return (f'<section id="{name}"><h2>{html.escape(title)}</h2><p class="note">{html.escape(note)}</p>'
            f'<div class="controls"><input id="{name}-filter" type="search" placeholder="filter: words all rows '
            f'shown must contain" aria-label="filter {html.escape(title)}"><span id="{name}-count"></span></div>'
            f'<div class="scroll"><table id="{name}-table" class="data"></table></div></section>')


def _json_for_script(data: Any) -> str:
    """JSON safe inside ``<script>``: no ``<``, ``>`` or ``&`` (so no ``</script>``), strict (no NaN)."""
    text = json.dumps(data, allow_nan=False, separators=(",", ":"))
    return text.replace("&", "\\u0026").replace("<", "\\u003c").replace(">", "\\u003e")


def write_report(out_dir: str | os.PathLike[str], plots: bool = True) -> Path:
    """Build ``report.html`` in a screening folder from the files in it.

    Reads ``screen.csv`` and ``screen.json`` (or ``sizing.csv`` and
    ``sizing.json``), draws :data:`BEST_PLOT_NAME` (the best ranked value per
    clutch, link and gear count, and against the 0-100 km/h time when the
    files have it) into the folder, and writes one page that needs nothing
    else: the run's options and certificate (:func:`certificate`), the plots,
    a table of the top rows and one of every class (click a header to sort,
    type to filter, click a row for its members, mode types, lever diagram
    ``diagrams/<stem>.svg`` and DP plots ``dp/<stem>/*.png``; the stem is
    :func:`diagram_stem`).

    Parameters
    ----------
    out_dir : path-like
        The ``--out`` folder of ``hevpg screen``.
    plots : bool
        Draw :data:`BEST_PLOT_NAME` (default True); the figures already in the
        folder are embedded either way.

    Returns
    -------
    pathlib.Path
        ``out_dir/report.html``, written atomically.

    Raises
    ------
    InputFileError
        Not a screening folder (the message names the missing file), or a file in it that cannot be read.
    """
    screen = read_screen_folder(out_dir)
    if plots:
        _draw_best_plot(screen)
    cert = certificate(screen)
    top_frame, extra = _requirement_columns(screen)
    embedded = screen.frame.head(MAX_ROWS_EMBEDDED)
    tables = {"top": _table(screen, top_frame, extra), "classes": _table(screen, embedded)}
    stems = {row["k"] for table in tables.values() for row in table["rows"]}
    data = {"tables": tables, "images": _design_images(screen.folder, stems), "maxShown": MAX_ROWS_SHOWN,
            "modeNames": {str(t): name for t, name in MODE_TYPE_NAMES.items()}}
    title = f"{'Sizing' if screen.kind == 'sizing' else 'Screening'} report: {screen.folder.resolve().name}"
    files = f"{screen.kind}.csv, {screen.kind}.json"
    page = "\n".join([
        '<!DOCTYPE html>', '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title><style>{PAGE_STYLE}</style><script>{ERROR_CAPTURE}</script></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f'<p class="note">Built from {html.escape(files)} of {html.escape(str(screen.folder))}; '
        "rebuild with <code>hevpg report DIR</code>. Every table: click a header to sort, click a row for details.</p>",
        _certificate_section(cert), _options_section(screen.summary), _references_section(screen.summary),
        _plots_section(screen.folder),
        _table_section("top", "Top designs", f"The {len(top_frame)} top rows of the run (--top), with their "
                                             "requirement figures when the run checked requirements."),
        _table_section("classes", "All classes", f"Every row of {screen.kind}.csv: {len(screen.frame)} rows."
                       if len(embedded) == len(screen.frame) else
                       f"The {len(embedded)} best rows by rank of the {len(screen.frame)} of {screen.kind}.csv "
                       "(all of them are in the CSV)."),
        f'<script type="application/json" id="report-data">{_json_for_script(data)}</script>',
        f"<script>{PAGE_SCRIPT}</script>", "</body></html>", ""])
    return write_text_atomic(screen.folder / REPORT_NAME, page)
