"""Tests of hybrid_pin.study.summary: best candidates, the Pareto front, failures.

Oracles: a brute-force Pareto front and pandas' own idxmin/idxmax."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from hybrid_pin.study import summary


def test_pareto_front_matches_brute_force():
    rng = np.random.default_rng(3)
    x, y = rng.random(60), rng.random(60)
    x[[4, 9]], y[7] = np.nan, np.nan
    x[20], y[20] = x[21], y[21]  # a tie: only the lower index is on the front
    front = set(summary.pareto_front(x, y).tolist())
    ok = np.isfinite(x) & np.isfinite(y)
    expected = set()
    for i in np.flatnonzero(ok):
        dominated = any((x[j] <= x[i] and y[j] >= y[i]) and (x[j] < x[i] or y[j] > y[i] or j < i)
                        for j in np.flatnonzero(ok) if j != i)
        if not dominated:
            expected.add(int(i))
    assert front == expected and front


def test_best_by_metric_matches_pandas(study, sync_table):
    best = summary.best_by_metric(study, sync_table)
    ok = sync_table[sync_table["status"] == "ok"]
    for col in study.metric_columns():
        entry = best[col]
        idx = ok[col].idxmax() if col in summary.MAXIMISED else ok[col].idxmin()
        assert entry["sense"] == ("max" if col in summary.MAXIMISED else "min")
        assert entry["best"][0]["value"] == ok.loc[idx, col]
    text = summary.format_summary(summary.summarize(study, sync_table), study.param_names)
    assert "peak_effort_ratio" in text and "failures by error type: none" in text


def test_force_axis_falls_back_to_the_largest_push_pull(study, sync_table):
    """Without a finite effort ratio (an actuator without an effort limit), the Pareto front is
    taken over the largest push/pull of any actuator."""
    df = sync_table.copy()
    df["peak_effort_ratio"] = np.inf
    label, force = summary.force_measure(study, df)
    cols = [c for c in study.metric_columns() if c.startswith(("push:", "pull:"))]
    assert label == "largest push/pull"
    np.testing.assert_array_equal(force, df[cols].max(axis=1).to_numpy())
    assert summary.summarize(study, df)["pareto"]["force"] == "largest push/pull"


def test_per_item_columns_take_the_sense_of_their_kind():
    """A rated capacity and a loop's transmission are maximised, an actuator's ratio minimised
    (oracle: the row of the largest / smallest value, picked by hand)."""
    import pandas as pd

    cols = ("rated_capacity:2.5", "min_transmission_deg:boom_cyl", "peak_effort_ratio:q2")
    fake = SimpleNamespace(metric_columns=lambda: cols, param_names=("x",))
    df = pd.DataFrame({"index": [0, 1, 2], "key": ["a", "b", "c"], "x": [0.1, 0.2, 0.3],
                       "status": ["ok"] * 3, cols[0]: [500.0, 900.0, 700.0],
                       cols[1]: [30.0, 10.0, 50.0], cols[2]: [0.4, 0.9, 0.2]})
    best = summary.best_by_metric(fake, df)
    assert [best[c]["sense"] for c in cols] == ["max", "max", "min"]
    assert [best[c]["best"][0]["index"] for c in cols] == [1, 2, 2]
