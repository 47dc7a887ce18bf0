"""A map adapted to a hand from Python (`LearnedMap.train_adapted`, `LearnedMap.refit`) as `dexmanip
train --real` and `dexmanip refit` make it: pairs observed on the twin by `dexmanip run explore`
and read by `dexmanip pairs` (docs/transfer.md)."""

import subprocess

import pytest

from dexmanip.control import LearnedMap


@pytest.fixture(scope="module")
def files(cli, tmp_path_factory):
    d = tmp_path_factory.mktemp("adapt")
    sim, nominal, log, real = (d / n for n in ("sim.bin", "map.bin", "explore.jsonl", "real.bin"))
    run = lambda *a: subprocess.run([cli, *map(str, a)], check=True, capture_output=True)
    run("collect", "--pairs", 1160, "--triangles", 20, "--seed", 1, "--quiet", "--out", sim)
    run("train", sim, "--trees", 10, "--cv", 0, "--quiet", "--out", nominal)
    run("run", "explore", "--steps", 60, "--hand", "twin", "--camera", "ideal", "--map", nominal, "--log", log)
    run("pairs", log, "--out", real)
    return sim, nominal, real


def test_train_adapted_records_the_observed_pairs(files):
    sim, _, real = files
    m = LearnedMap.train_adapted(sim, real, real_weight=3, n_estimators=10, seed=0)
    a = m.info()["adapted"]
    assert (a["sim_pairs"], a["real_weight"], len(a["logs"])) == (1160, 3, 1)
    assert a["real_pairs"] > 0 and m.info()["pairs"] == 1160 + a["real_pairs"]
    assert a["hands"] == ["twin of Yale OpenHand Model O, reality nominal"]


def test_refit_keeps_the_maps_forest_and_checks_its_pairs(files):
    sim, nominal, real = files
    m = LearnedMap.load(nominal)
    assert "adapted" not in m.info()
    r = m.refit(sim, real)
    assert r.info()["adapted"]["real_weight"] == 5
    # The observed pairs are not the map's simulated pairs; simulated pairs are not observed.
    with pytest.raises(ValueError, match="the map was trained on"):
        m.refit(real, real)
    with pytest.raises(ValueError, match="do not come from a hand"):
        LearnedMap.train_adapted(sim, sim, n_estimators=5)
    with pytest.raises(ValueError, match="need 1 to 1000"):
        LearnedMap.train_adapted(sim, real, real_weight=0, n_estimators=5)
