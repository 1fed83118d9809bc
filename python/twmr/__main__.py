"""``python -m twmr`` runs the ``twmr`` command."""

import sys

from twmr.cli import main

sys.exit(main())
