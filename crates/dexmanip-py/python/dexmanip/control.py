"""Alg. 1 of the paper -- closed-loop control of a point of manipulation (POM) -- over a hand and
a tracker written in Python, or the simulated Model O.

A hand is any object with ``limits()`` (a sequence of ``(min, max, max_step)`` per actuator, rad,
read once when the controller is built), ``read_actuators()`` (a sequence of positions, rad) and
``execute(step)`` (a float64 array, rad, already clamped to the limits). A tracker is any object
with ``observe()`` returning ``(contacts, pom)``: a 3 x 3 array (p1-p3 per row, m) and a 4 x 4
pose, palm frame. An exception raised inside them ends the run with a typed termination that
carries it (``outcome["exception"]``): a hand fault, a tracker failure after ``tracker_retries``,
or -- for :class:`GraspLost` -- a lost grasp. Alg. 1 itself never crashes on what they return.

``Simulation(sides, pom_height, rule=...)`` is the simulated Model O holding an object: pass it
as the hand and the tracker (native, fast) with the map ``"model"``, or wrap it in
:class:`SimulatedHand` and :class:`SimulatedTracker` (Python, to see what a hand of your own
costs) with the map ``sim.exact_map()`` or a :class:`LearnedMap`.

``table_one(map)`` and ``write_text(text, map)`` run the paper's experiments and return the same
records as ``dexmanip eval table1 --json`` and ``dexmanip write --json`` (SI units).

A keyword argument left at ``None`` takes the Rust default (``pom_control::ControllerParams``,
``TableOneParams``, the paper's forest), so Python and the command line run the same algorithm;
``rust_defaults()`` lists them.
"""

import numpy as np

from ._native import (
    ExactMap,
    GraspLost,
    LearnedMap,
    PomController,
    Simulation,
    rust_defaults,
    table_one,
    write_text,
)

__all__ = [
    "ExactMap",
    "GraspLost",
    "LearnedMap",
    "PomController",
    "Simulation",
    "SimulatedHand",
    "SimulatedTracker",
    "rust_defaults",
    "table_one",
    "write_text",
]


class SimulatedHand:
    """A hand written in Python over a :class:`Simulation` (what a hand of your own looks like)."""

    def __init__(self, sim):
        self.sim = sim

    def limits(self):
        return self.sim.limits()

    def read_actuators(self):
        return self.sim.read_actuators()

    def execute(self, step):
        # A lost grasp raises GraspLost from the simulation, which Alg. 1 reports as such.
        self.sim.execute(np.ascontiguousarray(step, dtype=np.float64))


class SimulatedTracker:
    """A tracker written in Python over a :class:`Simulation`."""

    def __init__(self, sim):
        self.sim = sim

    def observe(self):
        return self.sim.observe()
