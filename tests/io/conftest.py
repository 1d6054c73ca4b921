"""Short runs whose files and figures the io tests write, every command run once into --out, a reader of PNG headers."""

import contextlib
import io
import json
import struct

import pytest
from command_runs import COMMAND_RUNS

from hevpg_modes.cli import main
from hevpg_modes.components.params import load_powertrain
from hevpg_modes.cycles.drive_cycle import DriveCycle, load_cycle
from hevpg_modes.energy.dp import run_dp
from hevpg_modes.io.outputs.maps import export_engine_map, export_motor_map
from hevpg_modes.studies.compare import compare_topologies


@pytest.fixture(scope="session")
def short_cycle():
    us06 = load_cycle("us06")
    return DriveCycle("us06-20", us06.time_s[:21], us06.speed_m_s[:21])


@pytest.fixture(scope="session")
def dp_result(short_cycle, powertrain):
    return run_dp("1PG-1", short_cycle, powertrain)


@pytest.fixture(scope="session")
def compare_result(short_cycle):
    return compare_topologies(["1PG-1"], short_cycle, simulate=True)


@pytest.fixture(scope="session")
def png_size():
    """``png_size(path) -> (width, height)`` in pixels; fails unless the file is a PNG."""

    def read(path):
        data = path.read_bytes()[:24]
        assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
        return struct.unpack(">II", data[16:24])

    return read


@pytest.fixture
def captured(monkeypatch):
    """``captured(module)`` -> the list every figure that module saves is appended to (then written as usual)."""

    def capture(module):
        figures = []
        real = module.save_figure

        def save(figure, path):
            figures.append(figure)
            return real(figure, path)

        monkeypatch.setattr(module, "save_figure", save)
        return figures

    return capture


@pytest.fixture(scope="session")
def command_outputs(tmp_path_factory):
    """Every command of ``tests/command_runs.py::COMMAND_RUNS`` run once (in this process), each into its own ``--out`` folder.

    Returns ``{run: (printed JSON object, its out folder)}``; the folder also holds the component-map CSVs of
    ``export_engine_map``/``export_motor_map`` (run ``component_maps``, printed object None).  ~25 s in all.
    """
    root = tmp_path_factory.mktemp("commands")
    inputs = root / "inputs"
    inputs.mkdir()
    us06, udds = load_cycle("us06"), load_cycle("udds")
    cycle, cycle40 = inputs / "us06_20.csv", inputs / "udds_40.csv"
    DriveCycle("us06_20", us06.time_s[:21], us06.speed_m_s[:21]).to_frame().to_csv(cycle, index=False)
    DriveCycle("udds_40", udds.time_s[:41], udds.speed_m_s[:41]).to_frame().to_csv(cycle40, index=False)
    found = {}
    for run, (_, argv) in COMMAND_RUNS.items():
        out = root / run
        out.mkdir()
        filled = [a.format(cycle=cycle, cycle40=cycle40, out=out, screen_out=root / "screen",
                              parts_out=root / "parts") for a in argv]
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(io.StringIO()):
            code = main(filled)
        assert code == 0, f"hevpg {' '.join(filled)} exited {code}"
        found[run] = (json.loads(printed.getvalue()), out)
    maps = root / "component_maps"
    maps.mkdir()
    powertrain = load_powertrain()
    export_engine_map(powertrain.engine, maps / "engine_map.csv", maps / "engine_max_torque.csv")
    export_motor_map(powertrain.mg2, maps / "mg2_loss_map.csv")
    found["component_maps"] = (None, maps)
    return found
