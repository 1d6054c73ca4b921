import sys
from pathlib import Path

from hypothesis import settings

# Make tests/strategies.py importable without turning tests/ into a package.
sys.path.insert(0, str(Path(__file__).parent))

# Deterministic property tests: the same examples on every run and machine,
# so a CI result can be reproduced (set HYPOTHESIS_PROFILE=explore to search anew).
settings.register_profile("deterministic", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", deadline=None, print_blob=True)
import os  # noqa: E402

settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))


import pytest  # noqa: E402

from hevpg_modes.components.params import load_powertrain  # noqa: E402


@pytest.fixture(scope="session")
def powertrain():
    """The bundled thesis vehicle (engine, MGs, battery, road load), loaded once."""
    return load_powertrain()
