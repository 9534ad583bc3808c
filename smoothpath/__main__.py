"""``python -m smoothpath``: the ``smoothpath`` console script (``python -m smoothpath serve``)."""

import sys

from .cli import main

sys.exit(main())
