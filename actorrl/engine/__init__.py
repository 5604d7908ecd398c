"""Engines that run a simulation. ``reference`` is the compiled lock-step oracle."""
