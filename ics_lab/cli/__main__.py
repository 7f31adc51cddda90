"""``python -m ics_lab.cli ...`` is the ``ics-lab`` command."""

from ics_lab.cli import main

raise SystemExit(main())
