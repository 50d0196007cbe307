"""Motion for the Fetch: inverse kinematics now; planning and trajectories build on it."""
