"""Tools for testing backends: the conformance kit any backend can run.

    from handctl.testing import check_backend
    check_backend(lambda seed: MyHand(..., seed=seed))
"""

from .conformance import ConformanceReport, check_backend, frame_digest

__all__ = ["check_backend", "ConformanceReport", "frame_digest"]
