"""The million-frame stream and the reference's rows for it, made once per session."""

from __future__ import annotations

import diffkit
import pytest

#: Frames of the differential stream (issue 32: 10^6).
MILLION = 1_000_000


@pytest.fixture(scope="session")
def million() -> tuple[list, bytes, object]:
    """(stream, its driver encoding, the reference's rows)."""
    stream = diffkit.random_stream(MILLION, probes=60)
    return stream, diffkit.encode(stream), diffkit.reference_rows(stream)
