"""sttlog.memory.release gives freed heap memory back to the OS (glibc)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from sttlog.memory import _malloc_trim, release, reset_peak, status_mb


def _rss_mb() -> float:
    rss = status_mb("VmRSS")
    assert rss is not None, "no VmRSS in /proc/self/status"
    return rss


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


@pytest.mark.skipif(not sys.platform.startswith("linux"),
                    reason="/proc/self/status and clear_refs are Linux's")
def test_reset_peak_lowers_the_high_water_mark_to_the_current_rss():
    big = np.ones(200 * 2**20 // 8)  # 200 MB touched, then freed (mapped: back at once)
    del big
    before = status_mb("VmHWM")
    assert reset_peak()
    after = status_mb("VmHWM")
    assert before is not None and after is not None
    assert before - after > 150.0, (before, after)
    assert after <= _rss_mb() + 5.0
