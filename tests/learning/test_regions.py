"""Region lists: precedence, unlabelled exclusions, defaults, serialisation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from priamos.learning.regions import RegionList


def test_later_insertions_take_precedence():
    rl = RegionList(2)
    rl.insert([0, 0], [10, 10], "goal")
    rl.insert([2, 2], [4, 4], None)  # carve an unlabelled hole
    rl.insert([3, 3], [3.5, 3.5], "error")  # and an error inside the hole
    assert rl.classify([1, 1]) == "goal"
    assert rl.classify([2.5, 2.5]) is None
    assert rl.classify([3.2, 3.2]) == "error"
    assert rl.classify([11, 0]) is None
    assert rl.labels == ["error", None, "goal"]


def test_bounds_closed_and_infinite():
    rl = RegionList(2, default="error")
    rl.insert([0, -np.inf], [1, np.inf], None)
    assert rl.classify([1.0, 1e9]) is None
    assert rl.classify([1.0000001, 0]) == "error"
    assert rl.classify([np.nan, 0]) == "error"


def test_bad_regions():
    rl = RegionList(2)
    with pytest.raises(ValueError, match="2 bounds"):
        rl.insert([0], [1], "goal")
    with pytest.raises(ValueError, match="lo <= hi"):
        rl.insert([0, 2], [1, 1], "goal")
    with pytest.raises(ValueError, match="string or None"):
        rl.insert([0, 0], [1, 1], 3)
    with pytest.raises(ValueError, match="dim"):
        RegionList(0)


@given(
    st.lists(
        st.tuples(st.floats(-5, 5), st.floats(0, 3), st.sampled_from(["a", "b", None])), max_size=6
    )
)
def test_roundtrip_and_first_match(regions):
    rl = RegionList(1, default="out")
    for lo, w, label in regions:
        rl.insert([lo], [lo + w], label)
    arrays, meta = rl.to_arrays()
    back = RegionList.from_arrays(arrays, meta)
    assert back == rl
    for x in np.linspace(-6, 9, 31):
        expected = "out"
        for lo, w, label in reversed(regions):  # the newest first
            if lo <= x <= lo + w:
                expected = label
                break
        assert back.classify([x]) == expected
