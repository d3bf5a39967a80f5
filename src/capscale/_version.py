"""The package version: the one place it is written (pyproject reads it).

Bump it whenever the numerics change (the discrete operator, the membrane
load, the solver's stopping rules): every state file records it, so it tells
which solver made a state.  See CONTRIBUTING.md for what to regenerate.
"""
__version__ = "0.3.1"
