"""Forward closed-loop simulation: driver, supervisor, inner controllers, clutches, gearbox.

The open equivalent of the thesis's dSPACE ASM software-in-the-loop check
(Rajput 2023, ch. 4).  :func:`simulate` runs one step of each part in turn:
the driver (:mod:`.driver`), the supervisor holding the policy
(:mod:`.supervisor`, :mod:`.policy`), the clutches (:mod:`.clutches`,
:mod:`.shifting`), the engine controller (:mod:`.engine_control`), the torque
allocation (:mod:`.allocation`) and the gearbox dynamics (:mod:`.gearbox`);
:mod:`.summary` turns the records into results.  The model, its rules and
its tuning are described in ``docs/simulation.md``.
"""

from ..constants import THESIS_PRESETS
from ..errors import SimulationError
from ..thesis_tables import thesis_table_4_1
from .config import SimConfig
from .gearbox import Gearbox, GearState
from .loop import simulate
from .results import SimResult, speed_tracking
from .state import SimState
from .studies import DEFAULT_DP_SHIFT_COST_G, format_all_table, policy_frame, run_simulation, simulate_all
from .summary import energy_balance, summarise

__all__ = [
    "SimConfig",
    "SimResult",
    "SimState",
    "Gearbox",
    "GearState",
    "simulate",
    "run_simulation",
    "simulate_all",
    "format_all_table",
    "policy_frame",
    "speed_tracking",
    "energy_balance",
    "summarise",
    "thesis_table_4_1",
    "SimulationError",
    "THESIS_PRESETS",
    "DEFAULT_DP_SHIFT_COST_G",
]
