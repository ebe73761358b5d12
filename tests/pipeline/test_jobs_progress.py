"""Sweep jobs say what they are doing: a job waiting for another job's shared stage logs that it waits."""

from __future__ import annotations

import threading

from ippal.pipeline.jobs import _locked


def test_a_job_waiting_for_a_shared_stage_says_so(tmp_path):
    lock = tmp_path / ".pretrain-abc.lock"
    said: list[str] = []
    with _locked(lock, lambda: said.append("never")):
        assert said == [], "a free lock is taken without waiting"
        waiting = threading.Event()
        entered = threading.Event()

        def other_job() -> None:
            with _locked(lock, lambda: (said.append("waiting"), waiting.set())):
                entered.set()

        thread = threading.Thread(target=other_job)
        thread.start()
        assert waiting.wait(10), "the second job reports that it waits"
        assert not entered.is_set(), "and does wait for the lock"
    thread.join(10)
    assert entered.is_set() and said == ["waiting"]
