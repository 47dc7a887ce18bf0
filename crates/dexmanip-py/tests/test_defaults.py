"""Python's keyword defaults are the Rust defaults: every defaulted keyword of dexmanip.control
that has a Rust default is ``None``, and ``None`` gives the Rust value (``rust_defaults()``), so a
Python run and a command-line run of the same thing run the same algorithm."""

import inspect

import pytest

from dexmanip import control

SIDES = [0.073, 0.052, 0.073]
DEFAULTS = control.rust_defaults()

CALLABLES = {
    "PomController": control.PomController,
    "Simulation": control.Simulation,
    "LearnedMap.train": control.LearnedMap.train,
    "table_one": control.table_one,
}

# What the Rust defaults of Alg. 1 hold that Python does not take as a keyword.
NOT_KEYWORDS = {"PomController": {"goal"}}


@pytest.mark.parametrize("name", sorted(CALLABLES))
def test_every_keyword_with_a_rust_default_defaults_to_none(name):
    params = inspect.signature(CALLABLES[name]).parameters
    keys = set(DEFAULTS[name]) - NOT_KEYWORDS.get(name, set())
    assert keys, name
    for key in keys:
        assert key in params, f"{name} does not take {key}"
        assert params[key].default is None, f"{name}({key}=...) defaults to {params[key].default!r}"


def test_the_controller_built_with_no_keywords_has_the_rust_parameters():
    sim = control.Simulation(SIDES)
    assert control.PomController(sim, sim, "model").params == DEFAULTS["PomController"]


def test_a_keyword_given_replaces_its_default_alone():
    sim = control.Simulation(SIDES)
    rust = DEFAULTS["PomController"]
    given = control.PomController(
        sim, sim, "model", slow_radius=2 * rust["slow_radius"], land=not rust["land"]
    ).params
    assert given["slow_radius"] == 2 * rust["slow_radius"]
    assert given["land"] is (not rust["land"])
    assert {k: v for k, v in given.items() if k not in ("slow_radius", "land")} == {
        k: v for k, v in rust.items() if k not in ("slow_radius", "land")
    }


def test_the_simulation_puts_the_pom_at_the_rust_default_height():
    default = control.Simulation(SIDES)
    assert default.pom_height == DEFAULTS["Simulation"]["pom_height"]
    explicit = control.Simulation(SIDES, DEFAULTS["Simulation"]["pom_height"])
    assert default.start_pom == pytest.approx(explicit.start_pom, abs=1e-15)
    assert control.Simulation(SIDES, 0.06).pom_height == 0.06


def test_the_rust_defaults_are_the_papers_settings():
    # The figures the paper states (Sec. IV-B: 200 trees of depth 30; Sec. V-A: 500 waypoints,
    # the POM 5 cm above the grasp frame; Alg. 1's budget of 300 iterations): a binding that
    # mislaid a default would show it here too.
    assert DEFAULTS["LearnedMap.train"]["n_estimators"] == 200
    assert DEFAULTS["LearnedMap.train"]["max_depth"] == 30
    assert DEFAULTS["table_one"]["waypoints"] == 500
    assert DEFAULTS["Simulation"]["pom_height"] == pytest.approx(0.05)
    assert DEFAULTS["PomController"]["max_iterations"] == 300
