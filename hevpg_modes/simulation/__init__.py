"""Forward closed-loop simulation (being assembled from ``hevpg_modes.simulate``)."""
