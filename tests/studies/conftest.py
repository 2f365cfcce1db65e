"""One Dask LocalCluster of 2 workers for the study tests (started once: about 3 s)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from codesign_ocp.studies.engine import Engine


@pytest.fixture(scope="session")
def engine() -> Iterator[Engine]:
    with Engine.start(workers=2) as e:
        yield e
