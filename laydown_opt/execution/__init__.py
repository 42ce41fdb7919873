"""The compliant-pivot execution check: a profile executed on a free rigid payload with a
compliant, bristle-friction pivot and an elastic tension-only rope.

* :mod:`.params`: :class:`ExecutionParams` and the rope sizing.
* :mod:`.commands`: :class:`Commands` (commanded samples, quintic between them).
* :mod:`.model`: the CasADi model, its equilibrium and integrator.
* :mod:`.result`: :class:`ExecutionResult`.
* :mod:`.check`: :func:`execute_profile`, stiffness sweeps and Monte Carlo.
"""
