"""The judges: whether a final table is at its goals, tidy, tidy near where it stood, from the simulator's truth."""
