"""Declared packed-vector layouts: indices, pack/unpack, describe, errors, numba and pickling."""

import pickle

import numba
import numpy as np
import pytest

from flatbrake.errors import ParameterError
from flatbrake.layout import Layout, Slot

DEMO = Layout("demo-vector", [Slot("A", "m", 1.5, "first"), ("B", "s", -2.0), Slot("C")],
              enum="DemoIndex", tail="filter matrices")
DemoIndex = DEMO.index


def test_indices_follow_declaration_order():
    assert [int(DemoIndex.A), int(DemoIndex.B), int(DemoIndex.C)] == [0, 1, 2]
    assert DEMO.size == len(DEMO) == 3
    assert DEMO.names == ("A", "B", "C")
    assert DEMO.position("C") == 2
    assert DEMO["B"].unit == "s"


def test_pack_defaults_overrides_and_tail():
    np.testing.assert_array_equal(DEMO.pack(), [1.5, -2.0, 0.0])
    np.testing.assert_array_equal(DEMO.pack({"A": 3}, C=7.0), [3.0, -2.0, 7.0])
    v = DEMO.pack(tail=np.arange(4.0))
    assert v.shape == (7,)
    assert DEMO.unpack(v) == {"A": 1.5, "B": -2.0, "C": 0.0}


def test_pack_rejects_unknown_names_and_non_numbers():
    with pytest.raises(ParameterError, match=r"no slot 'D'; slots: A, B, C"):
        DEMO.pack(D=1.0)
    with pytest.raises(ParameterError, match=r"demo-vector.A = 'x' must be a real number"):
        DEMO.pack(A="x")
    with pytest.raises(ParameterError, match="no variable tail"):
        Layout("plain", [Slot("X")]).pack(tail=[1.0])


def test_duplicate_or_bad_names_are_programming_errors():
    with pytest.raises(ValueError, match="duplicate"):
        Layout("bad", [Slot("X"), Slot("X")])
    with pytest.raises(ValueError, match="upper-case"):
        Layout("bad", [Slot("x")])


def test_describe_lists_every_slot_with_unit():
    text = DEMO.describe(DEMO.pack(tail=[0.0, 0.0]))
    lines = text.splitlines()
    assert lines[0] == "demo-vector"
    assert lines[1].split()[:3] == ["A", "1.5", "m"]
    assert "2 values" in lines[-1] and "filter matrices" in lines[-1]
    with pytest.raises(ParameterError, match="shorter"):
        DEMO.describe([1.0])


def test_index_enum_compiles_and_pickles():
    @numba.njit
    def weighted(p):
        return p[DemoIndex.A] + 10.0 * p[DemoIndex.B]

    assert weighted(DEMO.pack()) == pytest.approx(1.5 - 20.0)
    assert pickle.loads(pickle.dumps(DemoIndex.B)) is DemoIndex.B
