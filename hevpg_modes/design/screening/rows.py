"""The typed row of a screening (:class:`ScreenRow`): one design class, its fields, units and meaning.

A row is a plain ``dict`` (so that it goes to JSON, CSV and pandas unchanged)
whose keys and value types are fixed by :class:`ScreenRow`, a
:class:`typing.TypedDict` that the type checker holds every producer and
consumer to. :data:`ROW_FIELDS` says what each field is, with its unit; the
CSV columns of ``screen.csv`` and the JSON rows of ``screen.json`` are these
fields (docs/screening.md).
"""

from __future__ import annotations

from typing import TypedDict

__all__ = ["ScreenRow", "ROW_FIELDS"]


class ScreenRow(TypedDict, total=False):
    """One design class of a screening, ranked (fields: :data:`ROW_FIELDS`)."""

    rank: int
    class_id: str
    design: str
    members: list[str]
    n_members: int
    n_pgs_effective: int
    idle_gears: int
    n_clutches: int
    status: str
    evaluated: bool
    total_fuel_g: float | None
    objective_g: float | None
    fuel_g_by_cycle: dict[str, float | None]
    lower_bound_g: float | None
    gap_pct: float | None
    shortfall_s: float
    max_shortfall_nm: float | None
    missed_wheel_energy_kj: float | None
    mode_types: list[int]
    time_per_mode_type_s: dict[str, float]
    tie_with_previous: bool
    saving_vs_presets_pct: float | None
    saving_vs_fewer_pct: float | None
    clutch_rank: int | None
    certificate: str | None
    _index: int


#: Field -> what it is, with its unit (the one description of a screening row).
ROW_FIELDS: dict[str, str] = {
    "rank": "position in the ranking, from 1 (design/objective.py: rank_key)",
    "class_id": "stable id of the design class (hash of its column-space keys)",
    "design": "the class's representative: its member with the fewest clutches",
    "members": "every design of the class (same operating modes, so the same DP result)",
    "n_members": "number of members",
    "n_pgs_effective": "gears that carry torque (an idle gear does not count)",
    "idle_gears": "gears of the representative that carry no torque",
    "n_clutches": "clutches of the representative",
    "status": "ok (follows every cycle, meets the SoC condition), shortfall, infeasible",
    "evaluated": "the DP was run (False: pruned by its lower bound, or never needed)",
    "total_fuel_g": "weighted total fuel of the DP over the cycles [g] (None: not evaluated or infeasible)",
    "objective_g": "the ranked value: weighted fuel + clutch cost + requirement penalty [g]",
    "fuel_g_by_cycle": "total fuel of the DP on each cycle [g]",
    "lower_bound_g": "certified lower bound of the objective [g] (Lagrangian bound + clutch cost)",
    "gap_pct": "the DP's certified optimality gap on its grid [%]",
    "shortfall_s": "seconds of the cycles whose demand the design cannot meet [s]",
    "max_shortfall_nm": "largest output-torque shortfall [N m]",
    "missed_wheel_energy_kj": "wheel energy demanded but not delivered [kJ]",
    "mode_types": "mode types (1-14) the class's operating modes amount to",
    "time_per_mode_type_s": "time the DP spends in each mode type [s]",
    "tie_with_previous": "within the DP's gap of the row above (the order of the two is not certain)",
    "saving_vs_presets_pct": "fuel saving against the best bundled preset of the gear count [%]",
    "saving_vs_fewer_pct": "fuel saving against the best design with one gear fewer [%]",
    "clutch_rank": "position among the ok rows with the same number of clutches, from 1",
    "certificate": "top (in the certified top k), clutches (among the certified best of its clutch count, "
                   "--top-per-group) or None (not certified; \"none\" in screen.csv)",
    "_index": "index of the class in the design space (internal)",
}
