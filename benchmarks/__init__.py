"""The product benchmarks a user runs, as modules: ``python -m benchmarks.NAME --help``."""
