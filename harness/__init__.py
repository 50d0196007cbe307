"""The benchmark harness: runs agents on seeded episodes and judges the final tables from the simulator.

Unlike the agents, the harness reads the simulator's truth (object and goal poses), to judge;
it never hands that truth to an agent. Installed as ``fetch_tidy.harness``.
"""

if __name__ != "fetch_tidy.harness":  # the folder imported by its bare name, from the repository root
    raise ImportError(
        "this folder is the package fetch_tidy.harness: import it as fetch_tidy.harness (after `pip install -e .`), "
        "not as 'harness'; a second copy would hold its own registries and classes"
    )
