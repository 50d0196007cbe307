"""Assets authored for fetch-tidy (data only)."""
