"""``python -m griprace`` runs the command-line interface."""

from griprace.cli import main

raise SystemExit(main())
