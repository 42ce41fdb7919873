"""``python -m laydown_opt`` is the ``laydown-opt`` command."""

import sys

from laydown_opt.cli import main

sys.exit(main())
