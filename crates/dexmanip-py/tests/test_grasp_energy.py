"""dexmanip.grasp and dexmanip.energy: the grasp frame, the energy model, data collection (the
same numbers as `dexmanip collect`), and bad input."""

import csv
import subprocess

import numpy as np
import pytest

import dexmanip
from dexmanip import energy, grasp

P = np.array([[0.03, 0.0, 0.1], [-0.02, 0.03, 0.1], [-0.02, -0.03, 0.1]])


def test_the_grasp_frame_is_a_rigid_pose_at_the_centroid():
    X = grasp.grasp_frame(P)
    R = X[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) > 0
    np.testing.assert_allclose(X[:3, 3], P.mean(axis=0), atol=1e-15)
    sides, radius = grasp.contact_triangle(P)
    np.testing.assert_allclose(sides[0], np.linalg.norm(P[0] - P[1]))
    assert radius == pytest.approx(grasp.virtual_radius(*sides))
    # calcTrans and invTrans undo each other: M = X t.
    M = X.copy()
    M[:3, 3] += X[:3, 2] * 0.05
    t = grasp.calc_trans(X, M)
    np.testing.assert_allclose(grasp.inv_trans(t, M), X, atol=1e-12)


def test_bad_geometry_is_a_value_error():
    with pytest.raises(ValueError):
        grasp.grasp_frame(np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], dtype=float))
    with pytest.raises(ValueError):
        grasp.grasp_frame(P[:2])
    with pytest.raises(ValueError):
        grasp.grasp_frame(np.full((3, 3), np.nan))
    with pytest.raises(ValueError):
        grasp.virtual_radius(0.01, 0.01, 0.05)
    not_rigid = np.eye(4)
    not_rigid[0, 0] = 2.0
    with pytest.raises(ValueError, match="rigid"):
        grasp.calc_trans(not_rigid, np.eye(4))


def test_the_model_o_grasps_table_one_object_4_and_its_map_matches_a_step():
    m = energy.HandModel.model_o()
    assert m.joint_count == 6 and "Model O" in m.name
    g = energy.Grasp.for_triangle(m, [0.073, 0.052, 0.073])
    v = g.validity()
    assert v["failure"] is None and all(t > 0 for t in v["tensions"])
    J = g.transition_map()
    assert J.shape == (6, 3) and np.isfinite(J).all()
    d = np.array([1e-4, 0.0, 0.0])
    nxt, twist = g.step(d)
    # The step's twist is the map's first column times the step, to first order.
    np.testing.assert_allclose(twist, J[:, 0] * 1e-4, atol=2e-8)
    assert nxt.actuation[0] == pytest.approx(g.actuation[0] + 1e-4)
    assert g.pom_transition_map(0.05).shape == (3, 3)
    ok, why = g.check_step(np.array([5.0, 0.0, 0.0]))
    assert not ok and why
    with pytest.raises(dexmanip.DexmanipError):
        g.step(np.array([5.0, 0.0, 0.0]))
    with pytest.raises(ValueError):
        g.step(np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError):
        g.step(np.zeros(2))
    with pytest.raises(ValueError):
        m.energy(np.zeros(5))
    assert m.energy(m.nominal_pose()) > 0


def test_model_files_round_trip_and_a_bad_field_is_named():
    m = energy.HandModel.model_o()
    back = energy.HandModel.from_json(m.to_json())
    assert back.to_json() == m.to_json()
    text = m.to_json().replace('"stiffness": 0.178', '"stiffness": -1.0', 1)
    with pytest.raises(ValueError, match="stiffness"):
        energy.HandModel.from_json(text)
    with pytest.raises(ValueError):
        energy.HandModel.from_json("{not json")


def test_collect_gives_the_numbers_of_the_command_line(tmp_path, cli):
    X, y, tri, report = energy.collect(300, 6, seed=3, rule="paper")
    assert X.shape == (300, 18) and y.shape == (300, 3) and tri.shape == (300,)
    assert report["pairs"] == 300
    out = tmp_path / "pairs.bin"
    csv_path = tmp_path / "pairs.csv"
    subprocess.run(
        [cli, "collect", "--pairs", "300", "--triangles", "6", "--seed", "3", "--rule", "paper",
         "--out", str(out), "--csv", str(csv_path)],
        check=True,
        capture_output=True,
    )
    with open(csv_path) as f:
        rows = list(csv.reader(f))
    table = np.array(rows[1:], dtype=float)
    np.testing.assert_array_equal(table[:, :18], X)
    np.testing.assert_array_equal(table[:, 18:21], y)
    np.testing.assert_array_equal(table[:, 21].astype(np.uint32), tri)
    # Same seed, same pairs; the other rule differs.
    X2, *_ = energy.collect(300, 6, seed=3, rule="paper")
    np.testing.assert_array_equal(X, X2)
    with pytest.raises(ValueError):
        energy.collect(10, 2, seed=1, rule="lax")
    with pytest.raises(ValueError):
        energy.collect(-1, 2, seed=1)
