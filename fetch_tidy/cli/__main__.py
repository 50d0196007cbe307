"""``python -m fetch_tidy.cli``."""

from fetch_tidy.cli import main

raise SystemExit(main())
