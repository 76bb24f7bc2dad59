"""request_fifo_priority: asked only with a priority; a refusal is a warning saying how to fix it.

The refusal is simulated (granting SCHED_FIFO would change the test process's own scheduling).
"""

import os

from omni_vehicle.pacing.realtime import request_fifo_priority


def test_fifo_priority_is_not_asked_for_priority_zero_and_a_refusal_is_a_warning(monkeypatch):
    class Log:
        lines = []

        def info(self, text):
            self.lines.append(("info", text))

        def warning(self, text):
            self.lines.append(("warning", text))

    def refuse(*args):
        raise PermissionError(1, "Operation not permitted")

    before = os.sched_getscheduler(0)
    log = Log()
    assert request_fifo_priority(0, log) is False and log.lines == []
    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    assert request_fifo_priority(50, log) is False
    assert log.lines[0][0] == "warning" and "Operation not permitted" in log.lines[0][1]
    assert "thread_priority" in log.lines[0][1]
    monkeypatch.undo()
    assert os.sched_getscheduler(0) == before
