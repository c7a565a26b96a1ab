"""Matplotlib figures of worlds and runs (imported lazily: matplotlib is slow to load).

* :mod:`~hybridnav.plots.style`: the house style and the one atomic figure writer.
* :mod:`~hybridnav.plots.world`: a world to scale; the world and plan figures.
* :mod:`~hybridnav.plots.ekm`: the EKM figures (Figs. 4-6).
* :mod:`~hybridnav.plots.trajectory`: what a run's figures show, from its record (no drawing).
* :mod:`~hybridnav.plots.artists`: the artists a run figure and its animation share.
* :mod:`~hybridnav.plots.run`: the navigation figures (Figs. 7-9).
* :mod:`~hybridnav.plots.animation`: a run as a GIF or MP4.
* :mod:`~hybridnav.plots.sweep`: a sweep's metric against a swept parameter.
"""
