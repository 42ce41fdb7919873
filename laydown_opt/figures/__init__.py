"""Figures, object-oriented matplotlib only (no backend is switched by library code).

* :mod:`.series`: one time series per source (plan or profile) and shared helpers.
* :mod:`.plan`: motor commands, angles, forces and margins, envelope trajectory, overview.
* :mod:`.animation`: the lay-down GIF and its key frame.
* :mod:`.envelope`: paper Figures 15a, 15b, 17, 18.
* :mod:`.save`: every plan figure, written all together or not at all.
"""
