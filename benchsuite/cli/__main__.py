"""``python -m benchsuite.cli``: the ``benchsuite`` command."""

import sys

from . import main  # the package's own entry point (within the cli layer)

sys.exit(main())
