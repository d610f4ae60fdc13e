"""``python -m gekko_tow`` is the ``gekko-tow`` command."""
import sys

from .interface.cli import main

sys.exit(main())
