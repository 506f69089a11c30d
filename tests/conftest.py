"""Shared test helpers: where the shared motion capture lives, the ballet problem."""
import json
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


@pytest.fixture(scope="module")
def problem():
    """(humanoid, reference) of CMU 05_06 (ballet) on subject 08's skeleton, the paper's clip."""
    from core.humanoid import build
    from core.mocap import load
    from core.reference import make_reference

    clip = load(mocap("cmu/amc/05_06.amc"), asf=mocap("cmu/asf/08.asf"))
    hum = build(clip)
    return hum, make_reference(clip, hum)


def pytest_sessionfinish(session):
    """An xdist worker hands its fault rows to the controller (pytest_testnodedown)."""
    import faults

    if hasattr(session.config, "workeroutput"):
        session.config.workeroutput["fault_rows"] = json.dumps(faults.ROWS)


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    """The controller gathers each xdist worker's fault rows (only called under xdist)."""
    import faults

    faults.merge(json.loads(getattr(node, "workeroutput", {}).get("fault_rows", "{}")))


def pytest_terminal_summary(terminalreporter):
    """Print the fault table (tests/faults.py) of the fault-injection tests that ran."""
    import faults

    lines = faults.table()
    if lines:
        terminalreporter.section("fault table")
        for line in lines:
            terminalreporter.write_line(line)
