"""The real-time pacer's deadlines and figures, on a scripted wall clock."""
from __future__ import annotations

import math

import pytest

from nurbs_cnc.pipeline.pacing import Pacer

TS = 1e-3


def test_an_early_step_waits_until_its_deadline_and_counts_its_slack_as_margin():
    pacer = Pacer(TS)
    pacer.start(10.0)
    assert pacer.wait(1, 10.0004) == pytest.approx(0.0006)
    assert pacer.wait(2, 10.0012) == pytest.approx(0.0008)
    run = pacer.run
    assert (run.steps, run.overruns, run.worst_lateness_s) == (2, 0, 0.0)
    assert run.margin_mean_s == pytest.approx(0.0007)
    assert run.margin_min_s == pytest.approx(0.0006)


def test_deadlines_are_absolute_a_late_step_is_released_at_once_and_the_next_can_catch_up():
    pacer = Pacer(TS)
    pacer.start(0.0)
    assert pacer.wait(1, 0.0035) == 0.0                    # 2.5 ms late: no wait
    assert pacer.wait(2, 0.0036) == 0.0                    # still 1.6 ms behind step 2's deadline
    assert pacer.wait(3, 0.0029) == pytest.approx(0.0001)  # caught up: step 3 is due at 3 ms
    run = pacer.run.to_dict(TS)
    assert run["overruns"] == 2 and run["paced_steps"] == 3
    assert run["worst_lateness_s"] == pytest.approx(0.0025)
    assert run["margin_min_s"] == pytest.approx(-0.0025)
    assert run["margin_mean_s"] == pytest.approx((-0.0025 - 0.0016 + 0.0001) / 3)
    assert run["margin"] == pytest.approx(run["margin_mean_s"] / TS)


def test_a_window_holds_the_steps_since_it_was_taken_and_the_run_holds_them_all():
    pacer = Pacer(TS)
    pacer.start(0.0)
    pacer.wait(1, 0.0015)
    first = pacer.take_window()
    pacer.wait(2, 0.0019)
    second = pacer.take_window()
    assert (first.steps, first.overruns, second.steps, second.overruns) == (1, 1, 1, 0)
    assert first.worst_lateness_s == pytest.approx(0.0005) and second.worst_lateness_s == 0.0
    assert pacer.run.steps == 2 and pacer.run.overruns == 1
    assert pacer.take_window().to_dict(TS) == {"overruns": 0, "worst_lateness_s": 0.0, "margin_mean_s": 0.0,
                                               "margin_min_s": 0.0, "margin": 0.0, "paced_steps": 0}
    assert math.isinf(pacer.take_window().margin_min_s)


def test_a_sample_time_that_is_not_positive_is_refused():
    with pytest.raises(ValueError, match="sample_time"):
        Pacer(0.0)
