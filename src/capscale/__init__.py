"""capscale: steady shapes of elastic capsules in planar extensional Stokes flow.

    >>> import capscale
    >>> st = capscale.solve("skalak", C=1.0, Ca=0.5)      # doctest: +SKIP
    >>> st.summary_line()                                 # doctest: +SKIP
"""
from ._cache import configure_numba_cache
from ._version import __version__

configure_numba_cache()
from .solver.geometry import Resolution, build_mesh  # noqa: E402 (after the cache set-up)
from .solver.state import State, StateFileError  # noqa: E402
from .solver.steady import SolverOptions, solve, steady_residual, velocity  # noqa: E402

load = State.load

__all__ = ["Resolution", "SolverOptions", "State", "StateFileError", "build_mesh", "load",
           "solve", "steady_residual", "velocity", "__version__"]
