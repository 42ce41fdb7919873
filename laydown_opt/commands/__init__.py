"""Sub-commands of the ``laydown-opt`` CLI (one module each: ``add_parser``, ``run``)."""
