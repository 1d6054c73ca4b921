"""hevpg_modes: planetary-gear hybrid powertrains, from topology to minimum-fuel control.

Layers (dependencies point one way, top to bottom)::

    topology   -> schema, files, validation
    dynamics   -> A_o, M, P, A = M A_o M^T, A*           (thesis eq. 3.11-3.17)
    classify   -> locked/coupled, dof, screening, 14 mode types, control freedom
    enumerate  -> all layouts and clutch states for 1-3 PGs
    components/, cycles -> engine, motors, battery, vehicle; drive cycles
    dp         -> minimum-fuel dynamic programming over a drive cycle
    simulate   -> forward closed-loop check of the DP policy
    plots, cli -> on top
"""

__version__ = "0.1.0"
