"""dexmanip.control: Alg. 1 over hands and trackers written in Python and over the simulated
Model O, typed terminations for Python exceptions, and the experiments' records."""

import numpy as np
import pytest

from dexmanip import control

SIDES = [0.073, 0.052, 0.073]


def goal_from(sim, dx=0.004):
    return np.array(sim.start_pom) + np.array([dx, 0.0, 0.0])


def test_a_python_hand_reaches_the_goal_as_the_native_one_does():
    native = control.Simulation(SIDES)
    g = goal_from(native)
    a = control.PomController(native, native, "model").reach(g)
    py = control.Simulation(SIDES)
    b = control.PomController(
        control.SimulatedHand(py), control.SimulatedTracker(py), py.exact_map()
    ).reach(g)
    assert a["reached"] and b["reached"], (a, b)
    assert a["iterations"] == b["iterations"]
    assert a["error"] == pytest.approx(b["error"], abs=1e-12)
    assert b["termination"] == "reached" and b["failure"] is None and b["exception"] is None


class Faulty(control.SimulatedHand):
    def __init__(self, sim, exc, after=2):
        super().__init__(sim)
        self.exc, self.after, self.calls = exc, after, 0

    def execute(self, step):
        self.calls += 1
        if self.calls > self.after:
            raise self.exc
        super().execute(step)


def test_python_exceptions_become_typed_terminations_that_carry_them():
    sim = control.Simulation(SIDES)
    boom = RuntimeError("overheated")
    o = control.PomController(Faulty(sim, boom), sim, "model").reach(goal_from(sim, 0.01))
    assert o["termination"] == "hand fault" and o["exception"] is boom
    assert "overheated" in o["failure"] and o["iterations"] == 3
    sim.reset()
    o = control.PomController(Faulty(sim, control.GraspLost("slipped")), sim, "model").reach(
        goal_from(sim, 0.01)
    )
    assert o["termination"] == "grasp lost" and isinstance(o["exception"], control.GraspLost)


class BadTracker:
    def __init__(self, answer):
        self.answer = answer

    def observe(self):
        if isinstance(self.answer, Exception):
            raise self.answer
        return self.answer


@pytest.mark.parametrize(
    "answer",
    [
        ValueError("camera unplugged"),
        None,
        (np.zeros((2, 3)), np.eye(4)),
        (np.zeros((3, 3)), np.eye(3)),
        ("a", "b"),
        (np.full((3, 3), np.nan), np.eye(4)),
    ],
)
def test_a_tracker_that_raises_or_returns_garbage_is_a_tracker_failure(answer):
    sim = control.Simulation(SIDES)
    o = control.PomController(sim, BadTracker(answer), "model").reach(goal_from(sim))
    assert o["termination"] == "tracker failure", o
    assert o["error"] == float("inf") and o["iterations"] == 0
    assert isinstance(o["exception"], Exception) or "grasp frame" in o["failure"] or o["failure"]


class WrongHand(control.SimulatedHand):
    def read_actuators(self):
        return [0.0, 1.0]


def test_a_hand_that_returns_the_wrong_shape_is_a_hand_fault_and_nothing_moves():
    sim = control.Simulation(SIDES)
    before = sim.read_actuators()
    o = control.PomController(WrongHand(sim), sim, "model").reach(goal_from(sim))
    assert o["termination"] == "hand fault" and isinstance(o["exception"], ValueError)
    assert sim.read_actuators() == before


def test_bad_construction_and_goals_are_value_errors():
    sim = control.Simulation(SIDES)

    class NoLimits(control.SimulatedHand):
        def limits(self):
            return [(1.0, 0.0, 0.1)] * 3

    with pytest.raises(ValueError):
        control.PomController(NoLimits(sim), sim, "model")
    with pytest.raises(ValueError):
        control.PomController(control.SimulatedHand(sim), control.SimulatedTracker(sim), "model")
    with pytest.raises(TypeError):
        control.PomController(sim, sim, "oracle")
    c = control.PomController(sim, sim, "model")
    with pytest.raises(ValueError):
        c.reach([np.nan, 0.0, 0.0])
    with pytest.raises(ValueError):
        control.Simulation([0.01, 0.01, 0.05])


def test_the_experiments_return_the_command_lines_records():
    rows = control.table_one("model", waypoints=2, seed=1, reachable=False)
    assert len(rows) == 5 and rows[0]["object"] == 1
    assert {"sides", "radius", "completed_100", "traveled_100", "completed_300"} <= set(rows[0])
    assert rows[0]["sides"] == pytest.approx([0.091, 0.061, 0.091])
    letters = control.write_text("C", "model")
    assert letters[0]["letter"] == "C" and letters[0]["reached"]
    assert letters[0]["ptp"] == pytest.approx(0.0191, abs=2e-3)
    with pytest.raises(ValueError):
        control.write_text("c1", "model")


def test_under_the_joint_stops_mpc_and_graph_write_the_c_greedy_loses():
    reached = [
        control.write_text("C", "model", rule="physical", planner=p)[0]["waypoints_reached"]
        for p in ("greedy", "mpc", "graph")
    ]
    assert reached == [0, 4, 4]


def test_a_controller_takes_a_planner_and_refuses_bad_ones():
    sim = control.Simulation(SIDES)
    o = control.PomController(sim, sim, "model", planner="mpc", horizon=2).reach(goal_from(sim))
    assert o["reached"], o
    with pytest.raises(ValueError, match="planner"):
        control.PomController(sim, sim, "model", planner="astar")
    with pytest.raises(ValueError, match="horizon"):
        control.PomController(sim, sim, "model", planner="mpc", horizon=0)
    with pytest.raises(ValueError, match='planner="mpc"'):
        control.PomController(sim, sim, "model", patience=3)
    with pytest.raises(ValueError, match="Simulation"):
        control.PomController(control.SimulatedHand(sim), sim, "model", planner="graph")
    with pytest.raises(ValueError, match="planner"):
        control.write_text("C", "model", planner="astar")


def test_a_stall_ends_a_goal_that_makes_no_progress_as_unreachable():
    sim = control.Simulation(SIDES)
    far = goal_from(sim, 0.5)  # half a metre away: the POM soon stops coming closer
    o = control.PomController(sim, sim, "model", stall=(5, 1e-3)).reach(far)
    assert o["termination"] == "unreachable" and o["iterations"] < 300, o
    with pytest.raises(ValueError, match="stall"):
        control.PomController(sim, sim, "model", stall=(0, 1e-3))
