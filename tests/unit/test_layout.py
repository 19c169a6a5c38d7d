"""The study's choice of layout (processes × threads per run) on 2 cores."""

import pytest

from indentdem.config import load_config
from indentdem.study import THREAD_EFFICIENCY, best_layout, estimated_steps, longest_first, makespan, plan_runs


def work_of(preset: str) -> list[float]:
    cfg = load_config(preset)
    return [estimated_steps(cfg, s, cfg.dt_over_zeta) for s in longest_first(cfg, plan_runs(cfg))]


def test_makespan_is_the_greedy_schedule_longest_first():
    # 5, 4, 3 on two single-thread jobs: 5 | 4 + 3 = 7.
    assert makespan([3, 5, 4], 2, 1) == 7
    # One job of 2 threads: (5 + 4 + 3) / (2 · efficiency).
    assert makespan([3, 5, 4], 1, 2) == pytest.approx(12 / (2 * THREAD_EFFICIENCY))
    assert makespan([], 2, 1) == 0


@pytest.mark.parametrize("preset", ["paper", "quick"])
def test_two_single_thread_runs_at_a_time_on_2_cores(preset):
    # The paper's slowest run is 45 % of its sweep's steps: at an efficiency of 0.93 two
    # 1-thread jobs (the longest alone on one core) still finish first.
    assert best_layout(work_of(preset), 2) == (2, 1)


def test_one_dominant_run_gets_every_thread():
    assert best_layout([100.0, 1.0, 1.0], 2) == (1, 2)
    assert best_layout(work_of("smoke"), 2) == (1, 2)  # its slowest run is 59 % of the steps
    assert best_layout(work_of("paper"), 1) == (1, 1)
