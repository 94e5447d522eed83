"""The realtime tests' rule for the machine's absences (cover_sim/freeze.py): a scenario is
run again only when it failed while a CPU stopped or the host took the CPUs, so a failure of
the nodes' own still fails."""
import math

import pytest

from cover_sim.freeze import MACHINE_TRIES, TICKS_PER_SECOND, FreezeWatch, machine_wide


class Scripted(FreezeWatch):
    """The machine away as scripted, one answer per failed run; no watchers started."""

    def __init__(self, away):
        super().__init__(threshold=0.003)
        self.script = list(away)

    def away(self, start, end):
        return self.script.pop(0)


def runs(outcomes):
    """A scenario that fails (False) or passes (True) in turn, counting its runs."""
    count = []

    def scenario():
        count.append(1)
        assert outcomes[len(count) - 1], f'run {len(count)} failed'
        return len(count)
    return scenario, count


def test_a_failure_with_no_stop_is_not_run_again():
    scenario, count = runs([False, True])
    with pytest.raises(AssertionError, match='run 1 failed'):
        Scripted(['']).retried(scenario, say=lambda text: None)
    assert len(count) == 1


def test_a_failure_while_the_machine_was_away_is_run_again_and_said():
    scenario, count = runs([False, True])
    said = []
    away = 'a CPU stopped for 25.0 ms'
    assert Scripted([away]).retried(scenario, say=said.append) == 2
    assert said == [f'failed while {away}, tried again: run 1 failed']


def test_failures_while_the_machine_was_away_end_after_the_last_try():
    scenario, count = runs([False] * MACHINE_TRIES)
    with pytest.raises(AssertionError, match=f'run {MACHINE_TRIES} failed'):
        Scripted(['the host took 30 % of the CPUs\' time'] * MACHINE_TRIES).retried(
            scenario, say=lambda text: None)
    assert len(count) == MACHINE_TRIES


def test_the_machine_stopped_only_where_every_cpu_stopped_at_once():
    late = {0: [(10.0, 0.020), (20.0, 0.010)], 1: [(10.005, 0.030), (30.0, 0.050)]}
    assert machine_wide(late, 0.003) == [(10.005, pytest.approx(0.015))]


def test_the_steal_share_is_the_ticks_taken_over_the_cpus_time():
    watch = Scripted([])
    watch.steal = [(0.0, 100), (1.0, 120), (2.0, 180)]
    cpus, hz = len(watch.cpus), TICKS_PER_SECOND
    assert watch.stolen(1.0, 2.0) == pytest.approx(60 / (hz * cpus))
    assert watch.stolen(0.5, 1.5) == pytest.approx(80 / (2.0 * hz * cpus))
    assert math.isnan(watch.stolen(1.5, 2.5))  # no sample after it yet
