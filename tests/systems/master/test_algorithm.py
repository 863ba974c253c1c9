"""The stepping algorithm against fake slaves: no FMU, microseconds per test.

``FakeSlave``'s output ``y`` is ``k * steps`` and ``x_out`` echoes the ``x_in``
it held over its last step (the ramp FMU of ``tests/systems/test_master.py``
in a few lines), so decimation, order and delays read straight off a trace.
"""

from __future__ import annotations

import pytest

from rpo.systems.errors import SystemStructureError
from rpo.systems.master.algorithm import FixedStepAlgorithm
from rpo.systems.master.scheduler import gauss_seidel_order

H0 = 0.1


class FakeSlave:
    def __init__(self, k: float) -> None:
        self.k, self.n, self.x_in = k, 0, 0.0
        self.out = {"y": 0.0, "x_out": 0.0}
        self.calls: list[tuple[float, float]] = []

    def do_step(self, t: float, h: float) -> None:
        self.calls.append((round(t, 9), round(h, 9)))
        self.n += 1
        self.out = {"y": self.k * self.n, "x_out": self.x_in}


class FakeExchange:
    """Connections ``dst <- src.y``; feed sets ``x_in`` from the latest publication."""

    def __init__(self, slaves: dict[str, FakeSlave], edges: list[tuple[str, str]]) -> None:
        self.slaves, self.edges = slaves, edges
        self.latest = {name: dict(s.out) for name, s in slaves.items()}  # as after initialisation

    def feed(self, name: str) -> None:
        for src, dst in self.edges:
            if dst == name:
                self.slaves[name].x_in = self.latest[src]["y"]

    def read_outputs(self, name: str) -> dict:
        return dict(self.slaves[name].out)

    def publish(self, name: str, values: dict) -> None:
        self.latest[name] = values


class Hooks:
    def __init__(self, drop=lambda name, t0, t1: False) -> None:
        self.drop, self.seen = drop, []

    def observe(self, name, t_end):
        self.seen.append((name, round(t_end, 9)))

    def keep(self, name, t_start, t_end):
        return not self.drop(name, t_start, t_end)


def run(n_ticks=10, algorithm="gauss-seidel", names=("fast", "slow"), k=None,
        edges=(("fast", "slow"), ("slow", "fast")), hooks=None):
    """Run ``n_ticks``; return the slaves and the per-tick trace of x_out after each tick."""
    k = k or {"fast": 1, "slow": 5}
    slaves = {"fast": FakeSlave(1.0), "slow": FakeSlave(10.0)}
    exchange = FakeExchange(slaves, list(edges))
    order = gauss_seidel_order(list(names), set(edges))
    algo = FixedStepAlgorithm(order, k, 0.0, H0, n_ticks, algorithm)
    trace = []
    for n in range(n_ticks):
        algo.tick(n, slaves, exchange, hooks)
        trace.append({name: s.out["x_out"] for name, s in slaves.items()})
    return slaves, trace


def test_decimation_steps_each_component_at_its_own_ticks():
    slaves, _ = run(n_ticks=10)
    assert [t for t, _ in slaves["fast"].calls] == pytest.approx([0.1 * n for n in range(10)])
    assert slaves["slow"].calls == [(0.0, 0.5), (0.5, 0.5)]


def test_last_slow_step_is_clipped_to_the_stop_time():
    slaves, _ = run(n_ticks=7)
    assert slaves["slow"].calls == [(0.0, 0.5), (0.5, 0.2)]  # 0.5 s would overrun the 0.7 s stop


def test_due_lists_components_in_order_with_clipped_steps():
    algo = FixedStepAlgorithm(["a", "b"], {"a": 1, "b": 5}, 1.0, H0, 7)
    assert algo.due(0) == [("a", pytest.approx(0.1)), ("b", pytest.approx(0.5))]
    assert algo.due(5) == [("a", pytest.approx(0.1)), ("b", pytest.approx(0.2))]
    assert algo.due(3) == [("a", pytest.approx(0.1))]
    assert algo.time(3) == 1.0 + 3 * H0  # computed from the tick, never accumulated


def test_gauss_seidel_hands_over_within_the_tick():
    _, trace = run()
    # fast is declared first, so slow's step at tick 5 reads the fast.y of that very tick (6)
    assert trace[5]["slow"] == 6.0
    assert trace[0]["slow"] == 1.0


def test_jacobi_delays_every_edge_by_one_step():
    _, trace = run(algorithm="jacobi")
    assert trace[5]["slow"] == 5.0  # fast.y as it was at the start of tick 5
    assert trace[0]["slow"] == 0.0
    assert trace[1]["fast"] == 10.0  # slow's tick-0 output, published at the end of tick 0


def test_end_of_step_publishes_when_the_step_is_over():
    _, trace = run(algorithm="end-of-step")
    # slow's step [0, 0.5] is seen by fast from tick 5 on, not from tick 1
    assert [trace[n]["fast"] for n in (1, 4, 5, 6)] == [0.0, 0.0, 10.0, 10.0]
    assert trace[5]["slow"] == 5.0  # fast's step has h0: end-of-step is Jacobi there


def test_loop_is_cut_at_the_first_declared_component():
    # slow declared first: it steps first and reads fast's previous output (the delayed edge)
    _, trace = run(names=("slow", "fast"))
    assert trace[0]["slow"] == 0.0 and trace[5]["slow"] == 5.0
    assert trace[0]["fast"] == 10.0  # ... while fast sees slow's output of the same tick


def test_slow_outputs_are_held_between_its_steps():
    _, trace = run(n_ticks=10)
    assert [trace[n]["fast"] for n in range(10)] == [0.0] + [10.0] * 5 + [20.0] * 4


def test_manipulator_drop_keeps_the_previous_value_downstream():
    hooks = Hooks(drop=lambda name, t0, t1: name == "slow" and t0 < 0.25)
    _, trace = run(hooks=hooks)
    assert [trace[n]["fast"] for n in range(10)] == [0.0] * 6 + [20.0] * 4
    assert ("slow", 0.5) in hooks.seen and ("slow", 1.0) in hooks.seen  # observers saw the dropped step


def test_cpu_time_is_accounted_per_component():
    slaves = {"a": FakeSlave(1.0)}
    algo = FixedStepAlgorithm(["a"], {"a": 1}, 0.0, H0, 3)
    cpu = {"a": 0.0}
    for n in range(3):
        algo.tick(n, slaves, FakeExchange(slaves, []), None, cpu)
    assert cpu["a"] > 0.0 and len(slaves["a"].calls) == 3


@pytest.mark.parametrize("algorithm, k, match", [("euler", {"a": 1}, "algorithm must be one of"),
                                                  ("jacobi", {"a": 0}, r"a: decimation 0")])
def test_bad_configuration_is_named(algorithm, k, match):
    with pytest.raises(SystemStructureError, match=match):
        FixedStepAlgorithm(["a"], k, 0.0, H0, 3, algorithm)
