"""The cameras' latency (``PomController(latency=...)``, ``pom_control::ControllerParams::latency``):
taken, bounded, and off by default."""

import pytest

from dexmanip import control

SIDES = [0.073, 0.052, 0.073]


def test_the_latency_is_taken_and_off_by_default():
    sim = control.Simulation(SIDES)
    assert control.PomController(sim, sim, "model").params["latency"] == 0
    assert control.PomController(sim, sim, "model", latency=2).params["latency"] == 2


def test_a_latency_above_thirty_frames_is_refused_by_name():
    sim = control.Simulation(SIDES)
    with pytest.raises(ValueError, match="latency"):
        control.PomController(sim, sim, "model", latency=31)


def test_told_a_latency_the_simulation_does_not_have_the_run_still_reaches_its_goal():
    # The simulation's cameras are prompt: a predictor told 2 frames plans from poses the object
    # has not reached, and the loop still closes on what it observes.
    sim = control.Simulation(SIDES)
    goal = [c + d for c, d in zip(sim.start_pom, [0.002, -0.001, 0.0])]
    out = control.PomController(sim, sim, "model", latency=2, tolerance=1e-3).reach(goal)
    assert out["reached"], out
