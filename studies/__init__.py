"""One-off investigations (a failure, a sensitivity, an ablation), as modules: ``python -m studies.NAME --help``.

Their tables go to ``docs/studies/RESULTS.md``, their write-ups beside it in ``docs/studies/``.
"""
