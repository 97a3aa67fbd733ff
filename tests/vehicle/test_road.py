"""Road segments and surface lookup."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from flatbrake.errors import ParameterError
from flatbrake.tyre.burckhardt import BURCKHARDT_SURFACES
from flatbrake.vehicle.params import RoadParams, RoadSegment
from flatbrake.vehicle.road import Road
from flatbrake.vehicle.tyre_spec import MagicFormulaSurface, TyreSpec

SURF = {"dry": BURCKHARDT_SURFACES["dry"], "ice": BURCKHARDT_SURFACES["ice"]}
JUMP = RoadParams(segments=(RoadSegment(start=0.0, surface="dry"), RoadSegment(start=15.0, surface="ice"),
                            RoadSegment(start=30.0, surface="dry")))


def test_segment_lookup_is_inclusive_at_the_start():
    road = Road(JUMP, SURF)
    idx = road.segment_index(np.array([-1.0, 0.0, 14.999, 15.0, 29.0, 30.0, 1e4]))
    assert list(idx) == [0, 0, 0, 1, 1, 2, 2]
    assert road.surface_at(15.0) == "ice" and road.surface_at(31.0) == "dry"


def test_pack_shares_rows_between_segments_of_one_surface():
    packed = Road(JUMP, SURF).pack(TyreSpec(kind="burckhardt"), 4000.0)
    assert packed.names == ("dry", "ice")
    assert list(packed.segment_surface) == [0, 1, 0]
    assert packed.table.shape[0] == 2
    assert packed.peak_mu[1] == pytest.approx(0.05, rel=1e-6)  # ice: c1 with c3 = 0


def test_pack_gives_the_peak_per_wheel_at_its_own_load():
    tyre = TyreSpec(kind="magic-formula")
    surfaces = {"dry": MagicFormulaSurface(B=10.0, C=1.65, D=0.9, E=0.1)}
    road = Road(RoadParams(), surfaces)
    one = road.pack(tyre, 4000.0)
    per_wheel = road.pack(tyre, (4000.0, 2500.0))
    assert per_wheel.peak_mu.shape == (1, 2)
    assert per_wheel.peak_mu[0, 0] == one.peak_mu[0]
    assert np.array_equal(per_wheel.table, one.table)
    assert per_wheel.peak_mu[0, 1] == tyre.peak_mu(surfaces["dry"], 2500.0)


def test_unknown_surface_is_named_with_the_defined_ones():
    with pytest.raises(ParameterError, match=r"segments\[1\].surface = 'ice'.*defined: dry"):
        Road(JUMP, {"dry": SURF["dry"]})


def test_each_wheel_meets_a_mu_jump_at_its_own_position():
    """Synthetic two-wheel check (a half car: front 1.2 m ahead, rear 1.4 m behind the reference)."""
    from flatbrake.vehicle.road import wheel_surfaces

    packed = Road(JUMP, SURF).pack(TyreSpec(kind="burckhardt"), 4000.0)
    offset = np.array([1.2, -1.4])
    wseg = np.array([int(s) for s in Road(JUMP, SURF).segment_index(offset)], dtype=np.int64)
    surf = np.zeros(2, dtype=np.int64)
    seen = {0: [], 1: []}
    for x in np.arange(0.0, 40.0, 0.01):
        wheel_surfaces(x, offset, packed.starts, packed.segment_surface, wseg, surf)
        for w in (0, 1):
            seen[w].append((round(x, 2), int(surf[w])))

    def switches(w: int) -> list[float]:
        rows = seen[w]
        return [b[0] for a, b in itertools.pairwise(rows) if a[1] != b[1]]

    # ice from 15 m, dry again from 30 m, each under its own wheel
    assert switches(0) == pytest.approx([15.0 - 1.2, 30.0 - 1.2], abs=0.011)
    assert switches(1) == pytest.approx([15.0 + 1.4, 30.0 + 1.4], abs=0.011)
