"""The tiny chain through DVC, run once per test session and shared by the integration tests.

Tests that change the project (tests/integration/test_staleness.py edits code, forces stages) restore
it byte for byte, so that every test sees what `dvc repro` made.
"""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def project(project_root, tmp_path_factory):
    from tests.integration.test_chain import TINY_CHAIN, dvc, make_project

    target = make_project(project_root, tmp_path_factory.mktemp("project"), TINY_CHAIN)
    result = dvc(["repro"], target)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return target
