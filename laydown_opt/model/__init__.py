"""The physics of the lay-down, with no solver, drive or figure code.

* :mod:`.geometry`: eq. (8), closure of the cable-payload triangle, rates and accelerations.
* :mod:`.dynamics`: eqs. (9)-(13), the one CasADi copy, and its vectorised evaluation.
* :mod:`.constraints`: the constraint families (slip, pivot, tension, side pull, stable)
  and their margins.
* :mod:`.envelope`: eqs. (18)-(22), the static and worst-case dynamic allowable region.
"""
