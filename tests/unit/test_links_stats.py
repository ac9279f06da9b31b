"""LinkStats and DelayHistogram: counts, quantiles within one bin, merging, JSON."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from qswarm_net.links import DROP_CAUSES, DelayHistogram, LinkStats

BIN_RATIO = 10 ** (1 / 20)   # 20 log-spaced bins per decade


def test_histogram_summaries_are_exact_and_quantiles_within_one_bin() -> None:
    rng = np.random.default_rng(6)
    values = rng.lognormal(mean=math.log(2e-3), sigma=1.5, size=5000)
    h = DelayHistogram(keep_samples=100)
    for v in values:
        h.add(float(v))
    assert h.count == 5000
    assert h.sum == pytest.approx(values.sum())
    assert (h.min, h.max) == (values.min(), values.max())
    assert h.mean == pytest.approx(values.mean())
    assert h.samples == values[:100].tolist()
    for q in (0.01, 0.1, 0.5, 0.9, 0.99):
        exact = float(np.quantile(values, q))
        assert exact / BIN_RATIO <= h.quantile(q) <= exact * BIN_RATIO
    assert h.quantile(0.0) == h.min and h.quantile(1.0) == h.max


def test_histogram_keeps_zero_and_huge_delays_in_their_edge_bins() -> None:
    h = DelayHistogram()
    h.add(0.0)
    h.add(500.0)
    assert h.counts[0] == 1 and h.counts[-1] == 1
    assert h.bin_edges(0) == (0.0, 1e-6)
    assert h.bin_edges(len(h.counts) - 1) == (100.0, math.inf)
    assert h.bin_edges(1)[1] == pytest.approx(1e-6 * BIN_RATIO)
    assert math.isnan(DelayHistogram().quantile(0.5))
    with pytest.raises(ValueError):
        h.quantile(1.5)


def test_merged_sums_every_counter_and_histogram() -> None:
    a, b = LinkStats(keep_samples=3), LinkStats(keep_samples=3)
    a.frames_sent, b.frames_sent = 2, 5
    a.bytes_sent, b.bytes_sent = 10, 20
    a.airtime_s, b.airtime_s = 0.5, 0.25
    a.drops["loss"], b.drops["loss"], b.drops["collision"] = 1, 2, 4
    for v in (1e-3, 2e-3):
        a.tx_delay.add(v)
    b.tx_delay.add(4e-3)
    b.rx_delay.add(1.0)
    m = LinkStats.merged([a, b])
    assert (m.frames_sent, m.bytes_sent, m.airtime_s) == (7, 30, 0.75)
    assert m.drops["loss"] == 3 and m.drops["collision"] == 4 and m.dropped == 7
    assert m.tx_delay.count == 3 and m.tx_delay.max == 4e-3 and m.tx_delay.min == 1e-3
    assert m.tx_delay.samples == [1e-3, 2e-3, 4e-3]
    assert m.rx_delay.count == 1
    assert LinkStats.merged([]).frames_sent == 0


def test_as_dict_is_json_and_names_every_drop_cause() -> None:
    s = LinkStats()
    s.tx_delay.add(1e-3)
    d = json.loads(json.dumps(s.as_dict()))
    assert set(d["drops"]) == set(DROP_CAUSES) == {
        "loss", "collision", "duty_cycle", "queue_full", "reassembly_timeout",
        "reassembly_evicted", "channel_busy"}
    assert d["tx_delay"]["count"] == 1 and d["tx_delay"]["max_s"] == 1e-3
    assert d["rx_delay"]["count"] == 0 and d["rx_delay"]["p50_s"] is None
