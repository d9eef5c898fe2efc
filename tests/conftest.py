"""Suite-wide settings: one BLAS thread, as the sttlog command line uses (sttlog.cli.main)."""

import pytest
from threadpoolctl import threadpool_limits


@pytest.fixture(autouse=True, scope="session")
def _one_blas_thread():
    with threadpool_limits(limits=1, user_api="blas"):
        yield
