"""Agents that act in FetchTidy-v0 (installed as ``fetch_tidy.agents``)."""
