"""Fixtures of the command tests."""

import pytest

from hevpg_modes.cycles.drive_cycle import DriveCycle, load_cycle


@pytest.fixture(scope="session")
def short_csv(tmp_path_factory):
    """The first 20 s of US06 as a cycle CSV file (what ``--cycle FILE`` reads)."""
    us06 = load_cycle("us06")
    path = tmp_path_factory.mktemp("cycle") / "us06_20.csv"
    DriveCycle("us06_20", us06.time_s[:21], us06.speed_m_s[:21]).to_frame().to_csv(path, index=False)
    return path
