"""``python -m quadsim`` is the ``quadsim`` command."""

from quadsim.cli import main

raise SystemExit(main())
