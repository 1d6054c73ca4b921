"""The smallest run of every ``hevpg`` command that prints JSON or writes files (tests/io/conftest.py runs them)."""

#: Every command that prints JSON, with the smallest inputs (1-PG presets, a 20/40-s cycle, coarse grids):
#: run name -> (schema of its ``--json`` object, argv with ``{cycle}``, ``{cycle40}`` and ``{out}`` to fill).
COMMAND_RUNS = {
    "modes": ("modes", ["modes", "1PG-1", "--json"]),
    "modes_presets": ("modes_presets", ["modes", "--list", "--json"]),
    "modes_symbolic": ("modes_symbolic", ["modes", "1PG-1", "--symbolic", "--json"]),
    "enumerate": ("enumerate", ["enumerate", "--pgs", "1", "--mg2-on-output", "--json", "--no-progress", "--workers", "1",
                                "--out", "{out}/rows.csv"]),
    "enumerate_table": ("enumerate_table", ["enumerate", "--pgs", "1", "--mg2-on-output", "--table", "--json",
                                            "--no-progress", "--workers", "1"]),
    "enumerate_designs": ("enumerate_designs", ["enumerate", "--pgs", "1", "--mg2-on-output", "--reach", "ev,input-split",
                                                "--json", "--no-progress", "--workers", "1", "--save-designs", "{out}"]),
    "cycles": ("cycles", ["cycles", "us06", "{cycle}", "--json"]),
    "maps": ("maps", ["maps", "--out", "{out}", "--cycle", "{cycle}", "--no-thesis-quintic", "--json"]),
    "dp": ("dp", ["dp", "--topology", "1PG-1", "--cycle", "{cycle}", "--grid", "coarse", "--json", "--out", "{out}"]),
    "compare": ("compare", ["compare", "--topologies", "1PG-1", "--cycle", "{cycle}", "--grid", "coarse", "--workers", "1",
                            "--json", "--out", "{out}"]),
    "simulate": ("simulate", ["simulate", "--topology", "1PG-1", "--cycle", "{cycle}", "--dt", "0.02", "--grid", "coarse",
                              "--json", "--no-plots", "--out", "{out}"]),
    "simulate_rule": ("simulate", ["simulate", "--topology", "1PG-1", "--cycle", "{cycle}", "--policy", "rule", "--dt",
                                   "0.02", "--json", "--no-plots", "--out", "{out}"]),
    # the 20-s slice cannot sustain the SoC on 2PG-2; 40 s of UDDS can, for every preset
    "simulate_all": ("simulate_all", ["simulate", "--all", "--cycle", "{cycle40}", "--dt", "0.02", "--grid", "coarse",
                                      "--json", "--no-plots", "--out", "{out}"]),
    "screen": ("screen", ["screen", "--pgs", "1", "--mg2-on-output", "--cycle", "{cycle}", "--top", "2", "--json",
                          "--no-progress", "--workers", "1", "--out", "{out}"]),
    "sizing": ("sizing", ["screen", "--pgs", "1", "--mg2-on-output", "--cycle", "{cycle}", "--top", "2", "--mg2-scale",
                          "1,1.5", "--json", "--no-progress", "--workers", "1", "--out", "{out}"]),
    "nlp": ("nlp", ["nlp", "--topology", "1PG-1", "--cycle", "{cycle}", "--slices", "20", "--max-iter", "30", "--json",
                    "--out", "{out}"]),
    "draw": ("draw", ["draw", "1PG-1", "--state", "CL2", "--json", "--out", "{out}"]),
    "report": ("report", ["report", "{screen_out}", "--json", "--no-plots"]),
    # a space screened in two parts into one folder, then merged (docs/screening.md, "Spaces in parts")
    "screen_part": ("screen", ["screen", "--pgs", "1", "--mg2-on-output", "--cycle", "{cycle}", "--top", "2", "--json",
                               "--no-progress", "--workers", "1", "--part", "1/2", "--out", "{parts_out}"]),
    "screen_part_2": ("screen", ["screen", "--pgs", "1", "--mg2-on-output", "--cycle", "{cycle}", "--top", "2",
                                 "--json", "--no-progress", "--workers", "1", "--part", "2/2", "--out", "{parts_out}"]),
    "merge_parts": ("screen", ["merge-parts", "{parts_out}", "--json", "--no-plots"]),
    "performance": ("performance", ["performance", "--topology", "1PG-1", "--follow", "none", "--json", "--out", "{out}"]),
}
