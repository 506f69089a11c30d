"""The fault table: each fault-injection test records what it injected and what survived.

    record("SIGKILL of the worker", runs=20, survived=20, lost="0 iterations")

conftest.py prints the table at the end of the session (pytest -q shows it after the
summary line), so CI logs carry the figures the issue asks for. Under pytest-xdist each
worker hands its rows to the controller at its end (conftest.py), which prints them all. A
test records only after its checks passed; a failing check fails the test, so a row never
claims a survival that did not happen.
"""
import collections

ROWS = collections.OrderedDict()
"""fault -> {"runs", "survived", "lost": [notes]}"""


def record(fault, runs=1, survived=None, lost=None):
    """Add `runs` injections of `fault`, `survived` of them survived (default all); `lost`:
    what was lost (None: nothing)."""
    row = ROWS.setdefault(fault, {"runs": 0, "survived": 0, "lost": []})
    row["runs"] += runs
    row["survived"] += runs if survived is None else survived
    if lost and lost not in row["lost"]:
        row["lost"].append(lost)


def merge(rows):
    """Add rows recorded elsewhere (another pytest-xdist worker's ROWS) to this table."""
    for fault, row in rows.items():
        record(fault, row["runs"], row["survived"])
        for note in row["lost"]:
            record(fault, 0, 0, note)


def table():
    """The rows as aligned text lines (empty when no fault test ran)."""
    if not ROWS:
        return []
    head = ("fault", "runs", "survived", "data lost")
    rows = [(k, str(v["runs"]), str(v["survived"]), "; ".join(v["lost"]) or "nothing") for k, v in ROWS.items()]
    widths = [max(len(r[i]) for r in [head] + rows) for i in range(4)]
    fmt = lambda r: "  ".join(c.ljust(w) if i in (0, 3) else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths)))
    return [fmt(head), fmt(tuple("-" * w for w in widths))] + [fmt(r) for r in rows]
