"""The static route at the worst load position over a period of the support: on a floating
slab (period = one segment of 6 fastenings) against a direct search over load positions on
a finer grid and over two segments; on a track of period 1 against the load over a
fastening."""

import numpy as np
import pytest

from railseat.lsr.static import static_lsr, static_worst_position
from railseat.params import load_track


def test_floating_slab_worst_position_against_a_direct_search():
    tr = load_track("metro-floating-slab")
    a = tr.fastening.spacing
    w = static_worst_position(tr)
    assert w.period_bays == 6
    # direct: 24 positions a spacing (the route's 8 are among them) over two segments,
    # every fastening of the model
    pos = np.arange(-6 * 24, 6 * 24) * a / 24
    direct = static_lsr(tr, pos).ratio.max()
    assert w.lsr <= direct + 1e-12
    assert w.lsr == pytest.approx(direct, abs=2e-3)
    # the worst fastening is an interior one, far above the one next to a joint (README:
    # 15.4 % on the first fastening of a segment under a load above it)
    assert w.fastening_class in (2, 3)
    first = static_lsr(tr, [0.0]).ratio[0]  # the model's central fastening is a first one
    assert first[np.argmin(np.abs(static_lsr(tr, [0.0]).fastening_offsets))] == \
        pytest.approx(0.154, abs=5e-4)
    assert w.lsr > 2.5 * 0.154
    assert "fastening 4 of 6" in w.describe() or "fastening 3 of 6" in w.describe()


def test_period_one_track_is_the_load_over_a_fastening():
    tr = load_track("zhai-ballasted-main-line")
    w = static_worst_position(tr)
    assert w.period_bays == 1 and w.fastening_class == 0
    assert w.load_position == pytest.approx(0.0, abs=1e-12)
    assert w.lsr == pytest.approx(static_lsr(tr, [0.0]).ratio[0].max(), rel=1e-12)
    assert "load over a fastening" in w.describe()
