"""Component models: engine, motor-generators, battery, vehicle road load.

``params`` loads a vehicle file into a :class:`~hevpg_modes.components.params.Powertrain`;
every default of the models is read from the bundled ``data/components/thesis_vehicle.yaml``
(``_defaults``), so that file is the one place where the thesis vehicle's numbers are written.
"""

__all__ = ["battery", "engine", "motor", "params", "vehicle"]
