"""Agents that act in FetchTidy-v0 (installed as ``fetch_tidy.agents``)."""

if __name__ != "fetch_tidy.agents":  # the folder imported by its bare name, from the repository root
    raise ImportError(
        "this folder is the package fetch_tidy.agents: import it as fetch_tidy.agents (after `pip install -e .`), "
        "not as 'agents'; a second copy would hold its own registries and classes"
    )
