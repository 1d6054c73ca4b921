"""Writers of ``hevpg simulate``'s files: time series, clutch events, summary JSON, policy, the --all table."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

__all__ = ["write_simulation", "write_all_table"]


def write_simulation(result, folder: Path, stem: str, every_s: float | None = None, dp_result=None) -> list[Path]:
    """Write one run's time series, clutch events, summary (with the energy flows) and the DP policy.

    Parameters
    ----------
    result : SimResult
    folder : Path
        Output directory (exists).
    stem : str
        File-name stem.
    every_s : float or None [s]
        Time step of the written time series (None: every step).
    dp_result : DPResult, optional
        The DP result the policy came from; its frame is written as ``<stem>_policy.csv``.

    Returns
    -------
    list of Path
        The files written.
    """
    files = []
    csv = folder / f"{stem}.csv"
    result.to_frame(every_s).to_csv(csv, index=False)
    files.append(csv)
    events = folder / f"{stem}_events.csv"
    result.events.to_csv(events, index=False)
    files.append(events)
    js = folder / f"{stem}.json"
    js.write_text(json.dumps({**result.to_dict(), "energy": result.energy}, indent=2, default=float))
    files.append(js)
    if dp_result is not None:
        policy_csv = folder / f"{stem}_policy.csv"
        dp_result.frame.to_csv(policy_csv, index=False)
        files.append(policy_csv)
    return files


def write_all_table(table: pd.DataFrame, folder: Path, cycle: str, supervisor: str) -> Path:
    """Write :func:`~hevpg_modes.simulation.simulate_all`'s table as CSV.

    Parameters
    ----------
    table : pandas.DataFrame
    folder : Path
        Output directory (exists).
    cycle, supervisor : str
        Names used in the file name.

    Returns
    -------
    Path
    """
    path = folder / f"sim_all_{cycle}_{supervisor}.csv"
    table.to_csv(path, index=False)
    return path
