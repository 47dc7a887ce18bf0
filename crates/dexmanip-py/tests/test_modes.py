"""The manipulation modes from Python: ``PomController(modes={...})`` sets
``pom_control::ModeParams`` field by field, every reached goal counts its iterations' modes, and a
bad field or value is a ``ValueError`` before anything runs."""

import pytest

from dexmanip import control

SIDES = [0.073, 0.052, 0.073]
RUST = control.rust_defaults()["PomController"]["modes"]


def test_a_mode_field_given_replaces_its_default_alone():
    sim = control.Simulation(SIDES)
    given = control.PomController(sim, sim, "model", modes={"react": True, "stuck_window": 30})
    modes = given.params["modes"]
    assert modes["react"] is True and modes["stuck_window"] == 30
    assert {k: v for k, v in modes.items() if k not in ("react", "stuck_window")} == {
        k: v for k, v in RUST.items() if k not in ("react", "stuck_window")
    }


def test_an_undisturbed_goal_is_normal_throughout_and_counted():
    sim = control.Simulation(SIDES)
    c = control.PomController(sim, sim, "model", modes={"react": True})
    start = sim.start_pom
    out = c.reach([start[0] + 0.004, start[1], start[2]])
    assert out["reached"], out
    counts = out["modes"]
    assert counts["normal"] == out["iterations"] and counts["normal"] > 0, out
    assert counts["slip"] == counts["stuck"] == counts["drop"] == 0, out


@pytest.mark.parametrize(
    "modes, what",
    [({"slipdrift": 0.002}, "slipdrift"), ({"slip_drift": -1.0}, "slip_drift"), ({"react": "yes"}, "react")],
)
def test_bad_mode_parameters_are_value_errors(modes, what):
    sim = control.Simulation(SIDES)
    with pytest.raises(ValueError, match=what):
        control.PomController(sim, sim, "model", modes=modes)
