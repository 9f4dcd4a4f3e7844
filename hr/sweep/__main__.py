"""``python -m hr.sweep``: the command line that names notebooks (:mod:`hr.studies.cli`); the
engine itself knows no study. Its own module, so that the runs and functions sent to worker
processes are hr.sweep's (not ``__main__``'s)."""

from hr.studies.cli import main

raise SystemExit(main())
