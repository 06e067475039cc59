"""numpy's and scipy's OpenBLAS on one thread: :func:`single_thread_openblas`.

pneumact calls BLAS only on single vectors and small dense systems: scipy's GMRES in the FEM
(dot products, axpy and norms of one DOF vector) and the Jacobian solves of the network and
chamber ODEs (tens of states). There a second OpenBLAS thread costs more than it does: after
each call its threads spin and take the core the element loop, PARDISO or the closing-location
worker needs (the push-up valve's level-0 contact stage with its worker: 33.4 s wall and 41.3 s
CPU with two OpenBLAS threads, 22.0 s and 21.9 s with one), and its threaded reductions round
differently from the serial ones, so the answers would depend on the machine's core count
(closing pressures 3e-11 apart, network times 1e-5: the ODE's tolerance). So the FEM's linear
solvers (:func:`fem.linsolve.make_solver`) and the ODE integrations call this first. MKL, and
with it PARDISO's threads (:mod:`fem.linsolve`), is left alone.
"""

from __future__ import annotations

__all__ = ["single_thread_openblas"]

_DONE: list[bool] = []  # process-wide: set once (the limit stays for the rest of the process)


def single_thread_openblas() -> None:
    """Hold every loaded OpenBLAS (numpy's and scipy's) to one thread for the rest of the
    process, once, by threadpoolctl (the maintained run-time setter of a loaded BLAS's threads,
    instead of ctypes calls into each OpenBLAS build's renamed symbols)."""
    if _DONE:
        return
    _DONE.append(True)
    import scipy.linalg  # noqa: F401 - loads scipy's OpenBLAS, so that the limit reaches it
    from threadpoolctl import ThreadpoolController

    ThreadpoolController().select(internal_api="openblas").limit(limits=1)
