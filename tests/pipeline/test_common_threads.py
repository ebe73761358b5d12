"""Threads of the stages: a launcher's OMP_NUM_THREADS wins over "every core"."""

import os

import torch

from ippal.pipeline.common import set_threads


def test_omp_num_threads_is_respected_and_otherwise_every_core_is_used(monkeypatch):
    before = torch.get_num_threads()
    try:
        monkeypatch.setenv("OMP_NUM_THREADS", "1")
        set_threads()
        assert torch.get_num_threads() == 1
        monkeypatch.delenv("OMP_NUM_THREADS")
        set_threads()
        assert torch.get_num_threads() == len(os.sched_getaffinity(0))
        monkeypatch.setenv("OMP_NUM_THREADS", "not-a-number")  # ignored, not a crash
        set_threads()
        assert torch.get_num_threads() == len(os.sched_getaffinity(0))
    finally:
        torch.set_num_threads(before)
