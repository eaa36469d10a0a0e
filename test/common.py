"""Helpers for tests: waiting on a steady clock."""
import time


def wait_for(predicate, timeout: float = 10.0, period: float = 0.05):
    """Poll ``predicate`` until it returns a truthy value or ``timeout`` (s) passes."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(period)
