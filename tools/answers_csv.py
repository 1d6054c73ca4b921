"""Write a screening JSON's certified rows as one of the docs' answers tables (docs/data/answers_<run>.csv).

Usage::

    python tools/answers_csv.py SCREEN_JSON OUT_CSV [--top 20]

One row per class, the columns docs/screening.md ("Answers with physical
transition costs") lists; reads back with ``pandas.read_csv(path)``.
"""

from __future__ import annotations

import argparse
import json

import pandas as pd

COLUMNS = ["rank", "objective_g", "total_fuel_g", "n_clutches", "n_pgs_effective", "idle_gears", "members",
           "status", "certificate", "gap_pct", "lower_bound_g", "tie_with_previous", "design"]


def answers_frame(result: dict, top: int) -> pd.DataFrame:
    """The best ``top`` rows of a screening result, with one ``fuel_<cycle>_g`` column per cycle."""
    records = []
    for row in result["rows"][:top]:
        rec = {k: row.get(k) for k in COLUMNS}
        members = rec["members"]
        rec["members"] = len(members) if isinstance(members, list) else members  # the class's design count
        for cycle, fuel in (row.get("fuel_g_by_cycle") or {}).items():
            rec[f"fuel_{cycle}_g"] = fuel
        records.append(rec)
    frame = pd.DataFrame.from_records(records)
    fuel_cols = [c for c in frame.columns if c.startswith("fuel_")]
    return frame[COLUMNS[:3] + fuel_cols + COLUMNS[3:]]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("screen_json")
    parser.add_argument("out_csv")
    parser.add_argument("--top", type=int, default=20)
    args = parser.parse_args()
    with open(args.screen_json, encoding="utf-8") as fh:
        result = json.load(fh)
    answers_frame(result, args.top).to_csv(args.out_csv, index=False)


if __name__ == "__main__":
    main()
