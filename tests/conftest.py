"""Shared test helpers: where the shared motion capture lives."""
import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
MOCAP = pathlib.Path(os.environ.get("RFC_MOCAP", ROOT.parent / "shared" / "mocap"))


def mocap(rel):
    """Path of a file under ../shared/mocap; skips the test only when the whole folder is absent."""
    if not MOCAP.is_dir():
        pytest.skip("../shared/mocap is not present on this machine")
    path = MOCAP / rel
    assert path.exists(), f"missing shared mocap file {path}"
    return path


def pytest_terminal_summary(terminalreporter):
    """Print the fault table (tests/faults.py) of the fault-injection tests that ran."""
    import faults

    lines = faults.table()
    if lines:
        terminalreporter.section("fault table")
        for line in lines:
            terminalreporter.write_line(line)
