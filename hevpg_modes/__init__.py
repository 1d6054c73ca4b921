"""hevpg_modes: planetary-gear hybrid powertrains, from topology to minimum-fuel control.

Layers, each importing only the layers above it::

    errors, constants, data_files     exceptions, names and units, bundled data files
    topology                          topology files: schema, parsing, validation, presets
    dynamics, classify, modes         A_o, M, A = M A_o M^T, A* (thesis eq. 3.11-3.17);
                                      locked/coupled, dof, the 14 mode types, control freedom
    state_keys, enumeration           exact keys of clutch states; every layout and clutch
                                      state of 1-3 planetary gears
    components, cycles, accounting    engine, motor-generators, battery, vehicle road load;
                                      drive cycles; the equivalent-fuel rule
    candidates, dp, compare           per-step candidates, minimum-fuel dynamic programming,
                                      comparison of topologies (thesis Table 3.3)
    simulation                        forward closed-loop check of a DP policy (thesis ch. 4)
    outputs, plots, cli               files, figures and the ``hevpg`` command, on top

Computations never write files or draw: :mod:`hevpg_modes.outputs` and
:mod:`hevpg_modes.plots` do, called by :mod:`hevpg_modes.cli`.
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
