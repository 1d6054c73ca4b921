"""``hevpg merge-parts``: one certified ranking of a space screened in parts (``hevpg screen --part I/N``)."""

from __future__ import annotations

import argparse

from hevpg_modes.base.run_control import OutputLock
from hevpg_modes.cli.common import check_positive, log, print_json
from hevpg_modes.design.screening.references import rank_text
from hevpg_modes.io.outputs.merge import KEEP_ROWS, merge_parts, write_merged
from hevpg_modes.io.outputs.report import certificate, read_screen_folder
from hevpg_modes.io.schemas import stamped

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``hevpg merge-parts`` parser to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-command collection of the ``hevpg`` parser.
    """
    p = subparsers.add_parser(
        "merge-parts",
        help="rank a space screened in parts (hevpg screen --part I/N --out DIR) as one: DIR/screen.csv, "
             "screen.json, report.html",
        description=(
            "Merge the finished parts DIR/part-I-of-N of hevpg screen ... --part I/N --out DIR into one certified "
            "ranking of the whole space: DIR/screen.csv (every DP-evaluated class and the best-ranked others), "
            "DIR/screen.json, DIR/top/, DIR/diagrams/ and DIR/report.html. Missing or unfinished parts are "
            "named, and the certificate then covers the parts present only. See docs/screening.md, "
            "'Spaces in parts'."
        ),
    )
    p.add_argument("dir", metavar="DIR", help="the --out folder of hevpg screen --part I/N")
    p.add_argument("--keep", type=int, default=KEEP_ROWS, metavar="N",
                   help=f"rows of the merged CSV besides the evaluated classes (default {KEEP_ROWS:,})")
    p.add_argument("--no-plots", action="store_true", help="no lever diagrams and no best_by_count.png")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``hevpg merge-parts``.

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    int
        Exit code.
    """
    check_positive(args.keep, "--keep", allow_none=False, minimum=1)
    # One merge at a time, and not while a run writes into DIR itself.
    with OutputLock(args.dir):
        merged = merge_parts(args.dir, keep=args.keep, log=log)
        written = write_merged(merged, plots=not args.no_plots)
    log(f"wrote {len(written)} files to {args.dir}")
    if args.json:
        print_json(stamped("screen", merged.summary))
        return 0
    _print(merged)
    return 0


def _print(merged) -> None:
    s, parts = merged.summary, merged.parts
    cert = certificate(read_screen_folder(merged.folder))
    print(f"{parts['count']} parts: {len(parts['present'])} merged"
          + (f", missing {_listed(parts['missing'])}" if parts["missing"] else "")
          + (f" (unfinished: {_listed(parts['unfinished'])})" if parts["unfinished"] else ""))
    if parts["missing"]:
        print(f"to finish: run the parts' hevpg screen command with --part I/{parts['count']} --out "
              f"{merged.folder} for each missing I (an unfinished part resumes), then hevpg merge-parts again")
    print(f"{s['designs']:,} designs, {s['design_classes']:,} classes, {s['dp_runs']:,} DPs, "
          f"{s['runtime_s']:.1f} s over the parts; cycles {', '.join(s['cycles'])}")
    verdict = {True: "yes", False: "no", None: "not for the whole space"}[cert["certified"]]
    print(f"certified: {verdict} ({cert['why']})")
    for p in s["presets"] + s.get("ranked", []):
        fuel = "-" if p.get("objective_g") is None else f"{p['objective_g']:.2f} g"
        where = rank_text(p) if p.get("rank") is not None else "not in the parts merged"
        print(f"{'rank' if p in s.get('ranked', []) else 'preset'} {p['name']}: {fuel} ({p['status']}), {where}")
    for b in s.get("best_per_clutches", []):
        print(f"certified #{b['clutch_rank']} with {b['n_clutches']} clutch(es): rank {b['rank']}, "
              f"{b['objective_g']:.2f} g ({b['design']})")
    print(f"{'rank':>4} {'status':<8} {'fuel g':>9} {'cert':<8} {'cl':>2} design")
    for r in s["rows"]:
        fuel = "-" if r["total_fuel_g"] is None else f"{r['total_fuel_g']:.2f}"
        print(f"{r['rank']:>4} {r['status']:<8} {fuel:>9} {r.get('certificate') or '-':<8} {r['n_clutches']:>2} "
              f"{r['design']}")


def _listed(indices: list) -> str:
    text = ", ".join(str(i) for i in indices[:10])
    return text + (f" and {len(indices) - 10} more" if len(indices) > 10 else "")
