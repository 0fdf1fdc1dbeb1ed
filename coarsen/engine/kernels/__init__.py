"""Numba kernels: the time steppers of the constrained mode system. They never touch files."""
