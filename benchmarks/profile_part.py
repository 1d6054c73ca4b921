"""Profile one part of a screening space in the main process (cProfile), pruned against finished parts.

    python benchmarks/profile_part.py --pgs 3 --links 2 --ratio 2 --clutches 4 --part 3/400 --prior DIR

``--prior DIR``: the ``--out`` of an ``hevpg screen --part I/N`` run whose
finished parts' top rows count for the k-th best (as a later part of that
run would use them; the split need not be the same, the classes are of the
same space).  Prints the phases with their times (stderr) and the 60
functions of the largest cumulative time (stdout); ``--stats FILE`` keeps
the profile for ``python -m pstats``.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import sys
import time
from pathlib import Path

from hevpg_modes.design.screening import make_screen_spec, screen
from hevpg_modes.design.screening.space import space_part


def prior_values(folder: Path) -> dict[str, float]:
    """Class id -> objective [g] of the ``ok`` top rows of every finished part in ``folder``."""
    values: dict[str, float] = {}
    for path in sorted(folder.glob("part-*/screen.json")):
        for r in json.loads(path.read_text()).get("rows") or []:
            if r.get("status") == "ok" and r.get("objective_g") is not None and "class_id" in r:
                values[r["class_id"]] = float(r["objective_g"])
    return values


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--pgs", type=int, default=3)
    p.add_argument("--links", type=int, default=2)
    p.add_argument("--ratio", default="2")
    p.add_argument("--clutches", type=int, default=4)
    p.add_argument("--part", default="3/400", help="I/N, as hevpg screen --part")
    p.add_argument("--prior", type=Path, default=None, help="the --out folder of finished parts of the same space")
    p.add_argument("--top", type=int, default=20)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--stats", default=None, help="also write the profile here")
    args = p.parse_args()
    index, count = (int(x) for x in args.part.split("/"))
    spec = make_screen_spec(args.pgs, links=args.links, ratio=args.ratio, max_clutches=args.clutches)
    part, _ = space_part(spec, index, count)
    prior = prior_values(args.prior) if args.prior else None
    t0 = time.perf_counter()

    def log(text: str) -> None:
        print(f"{time.perf_counter() - t0:7.1f} s  {text}", file=sys.stderr, flush=True)

    profile = cProfile.Profile()
    profile.enable()
    res = screen(part, ["us06"], top=args.top, workers=args.workers, presets=False, mode_cache="on", prior=prior,
                 log=log)
    profile.disable()
    log(f"{res.counts['dp_runs']} DPs, {res.counts['design_classes']:,} classes")
    if args.stats:
        profile.dump_stats(args.stats)
    pstats.Stats(profile).sort_stats("cumulative").print_stats(60)


if __name__ == "__main__":
    main()
