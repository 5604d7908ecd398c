"""Compiled (numba) kernels shared by every engine: randomness, steps, synchronisation."""
