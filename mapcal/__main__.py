"""``python -m mapcal`` runs the ``mapcal`` command."""

import sys

from mapcal.cli import main

sys.exit(main())
