"""Fixtures and Hypothesis profiles shared by every test folder.

tests/strategies.py, scenarios.py and specs.py import by their bare name from every
folder (pyproject.toml's ``pythonpath = ["tests"]``); tests/ is not a package.
"""

import os

import pytest
from hypothesis import settings

from hevpg_modes.components.params import load_powertrain

# Deterministic property tests: the same examples on every run and machine,
# so a CI result can be reproduced (set HYPOTHESIS_PROFILE=explore to search anew).
settings.register_profile("deterministic", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", deadline=None, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))


@pytest.fixture(scope="session")
def powertrain():
    """The bundled thesis vehicle (engine, MGs, battery, road load), loaded once."""
    return load_powertrain()


@pytest.fixture(scope="session", autouse=True)
def _mode_cache_in_tmp(tmp_path_factory):
    """Every test (and every command it runs) keeps the persistent mode cache in a temporary folder, never in ~/.cache."""
    os.environ["HEVPG_CACHE_DIR"] = str(tmp_path_factory.mktemp("hevpg-cache"))


@pytest.fixture
def first_args(monkeypatch):
    """``watch(owner, name, many=True)``: ``owner.name`` replaced, for the test, by a wrapper that records its first
    argument (its items with ``many``, else itself) in the returned list, then calls the real function."""

    def watch(owner, name: str, many: bool = True) -> list:
        calls: list = []
        real = getattr(owner, name)

        def recording(first, *args, **kwargs):
            if many:
                calls.extend(first)
            else:
                calls.append(first)
            return real(first, *args, **kwargs)

        monkeypatch.setattr(owner, name, recording)
        return calls

    return watch
