"""The kernels normalkit once ran through numba, kept as independent twins of the compiled ones in native/: each
states in Python the arithmetic, in order, that the C++ must reproduce bit for bit (tests/test_native.py)."""
