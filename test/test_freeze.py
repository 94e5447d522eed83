"""The realtime tests' rule for the machine's stops (cover_sim/freeze.py): a scenario is run
again only when it failed while a CPU stopped, so a failure of the nodes' own still fails."""
import pytest

from cover_sim.freeze import MACHINE_TRIES, FreezeWatch, machine_wide


class Scripted(FreezeWatch):
    """Stops as scripted, one answer per failed run; no watcher processes started."""

    def __init__(self, stops):
        super().__init__(threshold=0.003)
        self.script = list(stops)

    def stopped(self, start, end):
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
        Scripted([[]]).retried(scenario, say=lambda text: None)
    assert len(count) == 1


def test_a_failure_while_a_cpu_stopped_is_run_again_and_said():
    scenario, count = runs([False, True])
    said = []
    assert Scripted([[(1.0, 0.025)]]).retried(scenario, say=said.append) == 2
    assert len(said) == 1 and '25.0 ms' in said[0] and 'run 1 failed' in said[0]


def test_failures_while_cpus_stopped_end_after_the_last_try():
    scenario, count = runs([False] * MACHINE_TRIES)
    with pytest.raises(AssertionError, match=f'run {MACHINE_TRIES} failed'):
        Scripted([[(1.0, 0.02)]] * MACHINE_TRIES).retried(scenario, say=lambda text: None)
    assert len(count) == MACHINE_TRIES


def test_the_machine_stopped_only_where_every_cpu_stopped_at_once():
    late = {0: [(10.0, 0.020), (20.0, 0.010)], 1: [(10.005, 0.030), (30.0, 0.050)]}
    assert machine_wide(late, 0.003) == [(10.005, pytest.approx(0.015))]
