"""``python -m kr16kin`` = the ``kr16kin`` command."""

from .cli import main

raise SystemExit(main())
