"""The polyline distance (the deviation's) equals a brute-force distance to every segment."""

from __future__ import annotations

import numpy as np
import pytest

from sttlog.analysis.polyline import BLOCK, distances_to_polyline


def _brute(p: np.ndarray, v: np.ndarray) -> np.ndarray:
    if len(v) == 1:
        return np.hypot(*(p - v[0]).T)
    a, b = v[:-1][None], v[1:][None]  # (1, m-1, 2)
    ab = b - a
    den = (ab**2).sum(-1)
    t = np.where(den > 0, ((p[:, None] - a) * ab).sum(-1) / np.where(den > 0, den, 1), 0)
    foot = a + np.clip(t, 0, 1)[..., None] * ab
    return np.sqrt(((p[:, None] - foot) ** 2).sum(-1)).min(axis=1)


@pytest.mark.parametrize("seed", range(6))
def test_equals_the_brute_force_distance(seed):
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 5 * BLOCK))
    if seed % 2:  # a random walk: crossings, doubling back
        v = np.cumsum(rng.normal(size=(m, 2)) * 20.0, axis=0)
    else:  # a turn: the flown track beside it, in time order
        s = np.linspace(0.0, 3.0, m)
        v = np.column_stack([100 * np.cos(s), 100 * np.sin(s)])
    if m > 3:
        v[2] = v[1]  # a zero-length segment
    p = v[rng.integers(0, m, 300)] + rng.normal(size=(300, 2)) * 30.0
    np.testing.assert_allclose(distances_to_polyline(p, v), _brute(p, v), rtol=0, atol=1e-9)


def test_a_point_on_the_path_is_at_zero_and_an_empty_path_is_an_error():
    v = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    assert distances_to_polyline(np.array([[5.0, 0.0], [10.0, 4.0]]), v).tolist() == [0.0, 0.0]
    assert distances_to_polyline(np.array([[3.0, 4.0]]), v[:1]).tolist() == [5.0]
    with pytest.raises(ValueError, match="no vertex"):
        distances_to_polyline(np.zeros((1, 2)), np.zeros((0, 2)))
