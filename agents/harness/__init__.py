"""The benchmark harness: runs agents on seeded episodes and judges the final tables from the simulator.

Unlike the agents, the harness reads the simulator's truth (object and goal poses), to judge;
it never hands that truth to an agent.
"""
