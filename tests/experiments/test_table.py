"""Table 1 numbers from hand-made session records: medians, quartiles, the comparison sentences."""
import numpy as np
import pytest

from handcoach.learning.experiments import plan_table1
from handcoach.learning.table1 import (
    CSV_COLUMNS,
    SessionRecord,
    comparison,
    summarise,
    table_csv,
    table_markdown,
)
from handcoach.learning.metrics import average_performance, episodes_to_convergence, episodes_to_threshold


def record(column, learner, values, trial=1):
    v = np.asarray(values, dtype=float)
    return SessionRecord(f"{column}/{learner}/{trial}", (column,), learner, 0, trial, v,
                         ec=episodes_to_threshold(v), ec_band=episodes_to_convergence(v),
                         ap=average_performance(v), wall_s=0.0)


PLAN = plan_table1("tiny", columns=["cartpole-keyboard"], learners=["coach", "tamer"])


def test_median_and_quartiles_over_sessions():
    # APs 10, 20, 30, 40 (flat curves): median 25, quartiles 17.5 and 32.5 (linear interpolation).
    recs = [record("cartpole-keyboard", "coach", [ap] * 6, trial=k) for k, ap in enumerate([10, 20, 30, 40])]
    (row,) = [r for r in summarise(recs, PLAN) if r["learner"] == "coach"]
    assert (row["ap_median"], row["ap_q25"], row["ap_q75"]) == (25.0, 17.5, 32.5)
    assert row["sessions"] == 4 and row["planned"] == 1
    assert (row["paper_ec"], row["paper_ap"]) == (25, 4317)


def test_ec_and_its_band_variant():
    # Rises at episode 3 and stays: smoothed EC 3 (mean of 3..7 is 100 >= 90); band EC 3.
    rec = record("cartpole-keyboard", "coach", [10, 20, 100, 100, 100, 100, 100])
    assert (rec.ec, rec.ec_band, rec.ap) == (3, 3, 100.0)
    never = record("cartpole-keyboard", "tamer", [10, 100, 10, 100, 10, 100, 10])
    (row,) = [r for r in summarise([rec, never], PLAN) if r["learner"] == "tamer"]
    assert never.ec_band is None
    assert row["ec_band_settled"] == 0 and row["ec_band_median"] == 8.0  # one past the last episode


def test_a_learner_without_sessions_has_an_empty_row():
    rows = summarise([], PLAN)
    assert [r["sessions"] for r in rows] == [0, 0]
    assert rows[0]["ap_median"] is None
    text = table_csv(rows)
    assert text.splitlines()[0] == ",".join(CSV_COLUMNS)
    assert "| Cart-pole (keyboard) | COACH | – | 25 | – | 4,317 | – | 0/1 |" in table_markdown(rows)


def test_comparison_says_where_coach_is_ahead_and_where_not():
    coach = record("cartpole-keyboard", "coach", [50, 5000, 5000, 5000, 5000, 5000])
    tamer = record("cartpole-keyboard", "tamer", [200] * 6)
    (line,) = comparison(summarise([coach, tamer], PLAN))
    assert line.startswith("- Cart-pole (keyboard): COACH ahead on AP; no other learner reached half")
    assert line.endswith("EC: COACH 2, TAMER 1, each at its own level).")
    slow = record("cartpole-keyboard", "coach", [10, 10, 10, 10, 10, 150, 150, 150, 150, 150])
    fast = record("cartpole-keyboard", "tamer", [200] * 10)
    (line,) = comparison(summarise([slow, fast], PLAN))
    assert "COACH **not** ahead on AP and EC" in line and "EC 6 vs 1 for TAMER" in line


def test_markdown_formats_cartpole_thousands_and_dribbling_decimals():
    plan = plan_table1("tiny", columns=["dribble"], learners=["coach"])
    rows = summarise([record("dribble", "coach", [100.04, 104.8, 104.8, 104.8, 104.8])], plan)
    assert "| Ball dribbling | COACH | 1 [1–1] | 3 | 103.8 [103.8–103.8] | 104.8 |" in table_markdown(rows)
