"""A guard for tests of inputs that could block forever (a FIFO with no writer)."""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from pathlib import Path

import pytest


def returns_promptly(call: Callable[[], object], fifo: Path) -> BaseException | None:
    """The exception ``call`` raised (``None`` if none), failing the test if it blocks.

    ``call`` runs in a thread; if it is still blocked on ``fifo`` after 10 s, a writer end is
    opened to let it go on and the test fails.
    """
    outcome: list[BaseException | None] = []

    def run() -> None:
        try:
            call()
            outcome.append(None)
        except BaseException as exc:  # handed back to the test
            outcome.append(exc)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(timeout=10.0)
    if thread.is_alive():  # blocked in open(): a writer end lets it go on
        fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
        os.close(fd)
        thread.join(timeout=10.0)
        pytest.fail(f"reading {fifo.name} blocked (waited for a writer)")
    return outcome[0]
