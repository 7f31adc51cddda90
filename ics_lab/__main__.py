"""``python -m ics_lab ...`` is the ``ics-lab`` command."""

from ics_lab.cli import main

raise SystemExit(main())
