"""Assets authored for fetch-tidy (data only)."""

if __name__ != "fetch_tidy.assets":  # the folder imported by its bare name, from the repository root
    raise ImportError(
        "this folder is the package fetch_tidy.assets: import it as fetch_tidy.assets (after `pip install -e .`), "
        "not as 'assets'; a second copy would hold its own registries and classes"
    )
