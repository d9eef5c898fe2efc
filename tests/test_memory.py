"""sttlog.memory.release gives freed heap memory back to the OS (glibc)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from sttlog.memory import _malloc_trim, release


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise AssertionError("no VmRSS")


@pytest.mark.skipif(not sys.platform.startswith("linux") or _malloc_trim() is None,
                    reason="malloc_trim is glibc's (Linux); elsewhere release() does nothing")
def test_release_returns_fragmented_heap_memory():
    # raise glibc's dynamic mmap threshold (free one big mapped block), then make and free
    # many blocks below it: they come from the heap and stay resident once freed
    big = np.ones(30 * 2**20 // 8)  # below glibc's 32 MB cap of the threshold
    del big
    blocks = [np.ones(2 * 2**20 // 8) for _ in range(100)]  # 200 MB from the heap
    keep = blocks[::25]  # a few live blocks pin the heap's top
    del blocks
    before = _rss_mb()
    released = release()
    after = _rss_mb()
    assert released
    assert before - after > 100.0, (before, after)
    assert sum(float(b[0]) for b in keep) == len(keep)
