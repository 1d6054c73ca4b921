"""Screening of every design of a space by minimum fuel, with a certificate (``hevpg screen``, docs/screening.md)."""

from .result import ScreenResult
from .run import screen
from .space import DesignRecord, ScreenSpec, build_space, make_screen_spec

__all__ = ["screen", "ScreenResult", "ScreenSpec", "make_screen_spec", "build_space", "DesignRecord"]
