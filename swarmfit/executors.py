"""Deprecated name of :mod:`swarmfit.study_payload` (a study's payload and the function that runs one
of its runs; the executors themselves are :mod:`swarmfit.runner`'s): kept for one release."""
import warnings

from .study_payload import Payload, blas_one_thread, check_picklable, is_dask_client, run_task  # noqa: F401

__all__ = ["Payload", "run_task", "check_picklable", "blas_one_thread", "is_dask_client"]

warnings.warn("swarmfit.executors is deprecated (kept for one release): import swarmfit.study_payload",
              DeprecationWarning, stacklevel=2)
