"""One BLAS thread for `cell`'s own work: its matrices are small, and a second thread costs more than it gives.

Measured on 2 cores (OpenBLAS): `cell run tasks/sort_three.yaml` plans in 0.3 s
instead of 1.2 s, `cell plan` takes 1.2 s instead of 1.7 s. It also makes a run
in this process give the same bits as on a Dask worker (which sets
``OMP_NUM_THREADS=1``): BLAS sums in a different order on another thread count.
"""

from __future__ import annotations

from contextlib import contextmanager


@contextmanager
def one_blas_thread():
    """BLAS limited to one thread inside the block (then as it was)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield
