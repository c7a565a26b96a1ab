"""Simulator backends behind one interface (:class:`hybridnav.protocols.SimBackend`)."""
