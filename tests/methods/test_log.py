"""The training log: counts, the last 100 episodes, metrics rows in their documented columns."""

import pytest

from steerable.methods.log import METRICS, TrainingLog


def test_rows_have_the_documented_columns_and_recent_means():
    log = TrainingLog(episodes=200, log_every=3)
    for k in range(150):
        log.episode(success=k >= 100, length=k, stage=k % 2)
    log.global_step = 1000
    log.record(
        {
            name: 0.5
            for name in METRICS
            if name.startswith(("losses/", "values/", "inverse/", "charts/int", "charts/cov"))
        }
    )
    row = log.metrics[-1]
    assert tuple(row) == METRICS
    assert row["episodes"] == 150 and row["global_step"] == 1000
    assert row["charts/success_rate"] == pytest.approx(0.5), "the last 100 episodes: 50 of them succeeded"
    assert row["charts/episodic_length"] == pytest.approx(sum(range(50, 150)) / 100)
    assert log.cleared_episodes == 50 and log.first_cleared == 100 and log.max_stage == 1


def test_rows_are_logged_every_few_updates_and_on_the_last():
    log = TrainingLog(episodes=10, log_every=3)
    logged = []
    for update in range(7):
        if update == 6:
            log.num_episodes = 10
        logged.append(log.logs_now())
        log.update += 1
    assert logged == [False, False, True, False, False, True, True]


def test_state_round_trips():
    log = TrainingLog(episodes=10, log_every=1)
    log.episode(success=True, length=4, stage=0)
    again = TrainingLog(episodes=10, log_every=1)
    again.restore(*log.state())
    assert (again.num_episodes, again.first_cleared, list(again.recent["length"])) == (1, 0, [4.0])
