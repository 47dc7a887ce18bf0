"""Issue #22, items 3 and 4 for the Python package: bounded work (absurd sizes are ValueErrors
before anything is allocated, a fit stops within a second of Ctrl-C), every array layout gives
the C-order answer or a clear ValueError, a Python hand's NaN is a hand fault, and
KeyboardInterrupt or SystemExit raised by a Python hand or tracker reach the caller."""

import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from dexmanip import _native, control, energy
from dexmanip.forest import RandomForestRegressor

SIDES = [0.073, 0.052, 0.073]


@pytest.fixture(scope="module")
def pairs():
    F, T, _, _ = energy.collect(400, 10, seed=5)
    return F, T


# --- bounded work ----------------------------------------------------------------------------


@pytest.mark.parametrize("n", [10**12, 10**9, 10**7 + 1])
def test_absurd_collections_are_value_errors_before_anything_is_allocated(n):
    # 10**12 aborted the interpreter and 10**9 reached 12 GB before the bound (10**7 pairs).
    start = time.monotonic()
    with pytest.raises(ValueError, match="pairs"):
        energy.collect(n, 10, seed=0)
    assert time.monotonic() - start < 5.0
    with pytest.raises(ValueError, match="per triangle"):
        energy.collect(10**6, 10, seed=0)


def test_too_many_trees_is_a_value_error_in_python_words(pairs):
    F, T = pairs
    assert _native.MAX_TREES == 65536
    for fit in (
        lambda: RandomForestRegressor(n_estimators=2**24).fit(F, T),
        lambda: control.LearnedMap.train(F, T, n_estimators=2**24),
    ):
        with pytest.raises(ValueError) as e:
            fit()
        msg = str(e.value)
        assert "'n_estimators'" in msg and "65536" in msg and "16777216" in msg, msg
    # No Rust spellings ("Count(0)", "n_trees") in what a Python user reads.
    with pytest.raises(ValueError) as e:
        RandomForestRegressor(5, max_features=0).fit(F, T)
    assert str(e.value) == "The 'max_features' parameter must be a count of at least 1, got 0."
    with pytest.raises(ValueError) as e:
        RandomForestRegressor(5, max_features=19).fit(F, T)
    assert "Count(" not in str(e.value) and "got 19" in str(e.value), str(e.value)


CHILD = r"""
import sys, time
import numpy as np
from dexmanip import _native, control
from dexmanip.forest import RandomForestRegressor
X, y = _native.synthetic_15x3(20000, 1)
F = np.tile(X[:, :6], 3)
which = sys.argv[1]
print("fitting", flush=True)
try:
    if which == "forest":
        RandomForestRegressor(n_estimators=65536, random_state=0, n_jobs=2).fit(X, y)
    else:
        control.LearnedMap.train(F, y, n_estimators=65536, max_depth=30)
except KeyboardInterrupt:
    print("interrupted", time.monotonic(), flush=True)
    sys.exit(0)
print("finished", flush=True)
"""


@pytest.mark.parametrize("which", ["forest", "learned map"])
def test_a_fit_stops_within_a_second_of_ctrl_c(which):
    # Before: SIGINT during a fit was ignored until the fit (hours here) ended.
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, which.split()[0]],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        # Generous time to start on a loaded machine; the latency is measured from the signal.
        assert child.stdout.readline().strip() == "fitting"
        time.sleep(3.0)  # well inside the native fit (the issue: "SIGINT 3 s into a long fit")
        sent = time.monotonic()
        child.send_signal(signal.SIGINT)
        # A fit that ignores the signal would run for hours: 60 s is a failure, not a wait.
        out, _ = child.communicate(timeout=60)
        line = out.split()
        assert line and line[0] == "interrupted", out
        latency = float(line[1]) - sent
        assert child.returncode == 0
    finally:
        child.kill()
        child.wait()
    print(f"{which}: stopped {latency * 1000:.0f} ms after SIGINT")
    assert latency < 1.0, latency


# --- array layouts and shapes ----------------------------------------------------------------


def test_every_layout_trains_the_same_learned_map(pairs, tmp_path):
    F, T = pairs
    files = []
    for i, (f, t) in enumerate(
        [
            (F, T),
            (np.asfortranarray(F), np.asfortranarray(T)),
            (np.ascontiguousarray(F[::-1])[::-1], T.tolist()),  # a negative-stride view, a list
            (np.hstack([F, F])[:, :18], np.asfortranarray(T)[:, :]),  # a strided view
        ]
    ):
        path = tmp_path / f"m{i}.bin"
        control.LearnedMap.train(f, t, n_estimators=5, seed=3).save(str(path))
        files.append(path.read_bytes())
    assert all(f == files[0] for f in files[1:])


def test_learned_map_shapes_are_checked(pairs):
    F, T = pairs
    with pytest.raises(ValueError, match=r"features: expected a n × 18 array .* got 18 × 400"):
        control.LearnedMap.train(F.T, T)
    # The case: X (180, 10) holds as many values as 100 rows of 18 (it was accepted).
    with pytest.raises(ValueError, match="features: expected a n × 18 .* got 180 × 10"):
        control.LearnedMap.train(F[:100].reshape(180, 10), T[:100])
    with pytest.raises(ValueError, match="targets: expected a n × 3"):
        control.LearnedMap.train(F, T[:, :2])
    with pytest.raises(ValueError, match="400 rows but targets has 100"):
        control.LearnedMap.train(F, T[:100])
    with pytest.raises(ValueError, match="2-D"):
        control.LearnedMap.train(F.reshape(-1), T)


def test_the_native_forest_reads_every_layout_in_c_order():
    X, y = _native.synthetic_15x3(300, 2)
    kw = dict(
        n_estimators=4, max_depth=None, min_samples_split=2, min_samples_leaf=1,
        max_features=None, bootstrap=True, max_samples=None, max_leaf_nodes=None,
        seed=1, n_threads=1,
    )
    c = _native.Forest.fit(X, y, **kw)
    f = _native.Forest.fit(np.asfortranarray(X), np.asfortranarray(y), **kw)
    assert c.to_bytes() == f.to_bytes()
    np.testing.assert_array_equal(c.predict(np.asfortranarray(X)), c.predict(X))
    np.testing.assert_array_equal(c.predict(X[::2]), c.predict(np.ascontiguousarray(X[::2])))


def test_grasp_functions_read_every_layout_in_c_order():
    P = np.array([[0.03, 0.0, 0.1], [-0.02, 0.03, 0.11], [-0.02, -0.03, 0.1]])
    X = _native.grasp_frame(P)
    np.testing.assert_array_equal(_native.grasp_frame(np.asfortranarray(P)), X)
    assert _native.contact_triangle(np.asfortranarray(P)) == _native.contact_triangle(P)
    M = X.copy()
    M[:3, 3] += 0.05 * X[:3, 2]
    t = _native.calc_trans(X, M)
    np.testing.assert_array_equal(_native.calc_trans(np.asfortranarray(X), np.asfortranarray(M)), t)


class ColumnMajorTracker(control.SimulatedTracker):
    """A tracker whose arrays are Fortran-ordered (as a MATLAB or Eigen bridge hands them)."""

    def observe(self):
        c, m = self.sim.observe()
        return np.asfortranarray(c), np.asfortranarray(m)


def test_a_column_major_tracker_runs_as_a_row_major_one():
    goal = lambda sim: np.array(sim.start_pom) + [0.004, 0.0, 0.0]  # noqa: E731
    a_sim = control.Simulation(SIDES)
    a = control.PomController(a_sim, control.SimulatedTracker(a_sim), "model").reach(goal(a_sim))
    b_sim = control.Simulation(SIDES)
    b = control.PomController(b_sim, ColumnMajorTracker(b_sim), "model").reach(goal(b_sim))
    # Before: "pom: not a rigid transform" (and silently transposed contacts).
    assert b["termination"] == "reached", b
    assert (a["iterations"], a["error"]) == (b["iterations"], b["error"])


def test_column_major_waypoints_are_read_in_c_order():
    sim = control.Simulation(SIDES)
    start = np.array(sim.start_pom)
    w = np.array([start + [0.003, 0, 0], start + [0.003, 0.002, 0]])
    a = control.PomController(sim, sim, "model").run_waypoints(w)
    sim.reset()
    b = control.PomController(sim, sim, "model").run_waypoints(np.asfortranarray(w))
    assert [o["error"] for o in a] == [o["error"] for o in b]
    with pytest.raises(ValueError, match="waypoints: expected a n × 3"):
        control.PomController(sim, sim, "model").run_waypoints(w.T)


# --- Python hands: NaN, KeyboardInterrupt, SystemExit ----------------------------------------


class NaNHand(control.SimulatedHand):
    def read_actuators(self):
        return [float("nan"), 0.0, 0.0]


def test_a_hand_reading_nan_is_a_hand_fault_and_nothing_moves():
    sim = control.Simulation(SIDES)
    before = sim.read_actuators()
    o = control.PomController(NaNHand(sim), sim, "model").reach(
        np.array(sim.start_pom) + [0.004, 0.0, 0.0]
    )
    # Before: the run idled to its iteration limit.
    assert o["termination"] == "hand fault", o
    assert isinstance(o["exception"], ValueError) and "non-finite" in o["failure"]
    assert o["iterations"] == 1 and sim.read_actuators() == before


class Raising(control.SimulatedHand):
    def __init__(self, sim, exc, after=2):
        super().__init__(sim)
        self.exc, self.after, self.calls = exc, after, 0

    def execute(self, step):
        self.calls += 1
        if self.calls > self.after:
            raise self.exc
        super().execute(step)


@pytest.mark.parametrize("exc", [KeyboardInterrupt, SystemExit])
def test_keyboard_interrupt_and_system_exit_in_a_hand_end_the_run_and_propagate(exc):
    sim = control.Simulation(SIDES)
    hand = Raising(sim, exc(), after=2)
    c = control.PomController(hand, sim, "model")
    goal = np.array(sim.start_pom) + [0.01, 0.0, 0.0]
    # Before: a "hand fault" outcome, and the script went on.
    with pytest.raises(exc):
        c.reach(goal)
    assert hand.calls == 3  # nothing was commanded after the interrupt
    with pytest.raises(exc):
        c.run_waypoints(np.array([goal, goal + [0.001, 0, 0]]))
    assert hand.calls == 4  # the second waypoint never ran
    # The controller is usable again once the hand is.
    hand.after = 10**9
    assert c.reach(goal)["termination"] != "hand fault"


class InterruptedTracker(control.SimulatedTracker):
    def __init__(self, sim):
        super().__init__(sim)
        self.calls = 0

    def observe(self):
        self.calls += 1
        raise KeyboardInterrupt


def test_keyboard_interrupt_in_a_tracker_is_not_retried_and_propagates():
    sim = control.Simulation(SIDES)
    tracker = InterruptedTracker(sim)
    c = control.PomController(sim, tracker, "model", tracker_retries=3)
    with pytest.raises(KeyboardInterrupt):
        c.reach(np.array(sim.start_pom) + [0.004, 0.0, 0.0])
    assert tracker.calls == 1
