"""``python -m laydown_opt`` is the ``laydown-opt`` command."""

import sys

from .cli import main

sys.exit(main())
