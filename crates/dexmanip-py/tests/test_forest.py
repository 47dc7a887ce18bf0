"""dexmanip.forest.RandomForestRegressor beyond scikit-learn's checks: its parameters' semantics,
dtypes and layouts, pipelines, pickling, the CLI's model files, and bad input."""

import pickle
import subprocess

import numpy as np
import pytest
from sklearn.ensemble import RandomForestRegressor as SkForest
from sklearn.exceptions import NotFittedError
from sklearn.model_selection import cross_val_score
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from dexmanip.forest import RandomForestRegressor


def data(n=400, p=5, k=2, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, size=(n, p))
    y = np.column_stack([np.sin(3 * X[:, 0]) + X[:, 1] ** 2, X[:, 0] * X[:, 2]][:k])
    return X, y


def test_accuracy_matches_scikit_learn_on_the_same_data():
    X, y = data(1200)
    Xt, yt = data(600, seed=1)
    ours = RandomForestRegressor(100, random_state=0, n_jobs=2).fit(X, y).score(Xt, yt)
    theirs = SkForest(100, random_state=0, n_jobs=2).fit(X, y).score(Xt, yt)
    assert abs(ours - theirs) < 0.01, (ours, theirs)
    assert ours > 0.9


def test_same_seed_same_forest_on_any_number_of_jobs_and_another_seed_differs():
    X, y = data()
    a = RandomForestRegressor(30, random_state=7, n_jobs=1).fit(X, y).predict(X)
    b = RandomForestRegressor(30, random_state=7, n_jobs=2).fit(X, y).predict(X)
    c = RandomForestRegressor(30, random_state=8, n_jobs=2).fit(X, y).predict(X)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_dtypes_and_layouts_give_the_same_predictions():
    X, y = data()
    m = RandomForestRegressor(20, random_state=0).fit(X, y)
    ref = m.predict(X)
    Xf = np.asfortranarray(X)
    np.testing.assert_array_equal(m.predict(Xf), ref)
    np.testing.assert_allclose(m.predict(X.astype(np.float32)), ref, atol=0.2)
    np.testing.assert_array_equal(m.predict(X.tolist()), ref)
    # Fitting on float32 or Fortran-ordered data is the same as on their float64 conversion.
    m32 = RandomForestRegressor(20, random_state=0).fit(X.astype(np.float32), y)
    m64 = RandomForestRegressor(20, random_state=0).fit(X.astype(np.float32).astype(np.float64), y)
    np.testing.assert_array_equal(m32.predict(X), m64.predict(X))
    mf = RandomForestRegressor(20, random_state=0).fit(Xf, np.asfortranarray(y))
    np.testing.assert_array_equal(mf.predict(X), ref)


def test_single_output_predicts_a_vector_and_multi_output_a_matrix():
    X, y = data(k=2)
    assert RandomForestRegressor(5, random_state=0).fit(X, y[:, 0]).predict(X).shape == (400,)
    assert RandomForestRegressor(5, random_state=0).fit(X, y).predict(X).shape == (400, 2)
    one = RandomForestRegressor(5, random_state=0).fit(X, y)
    out = np.empty(2)
    one.predict_into(np.ascontiguousarray(X[3]), out)
    np.testing.assert_array_equal(out, one.predict(X[3:4])[0])


def test_max_leaf_nodes_bounds_every_tree_and_max_samples_shrinks_them():
    X, y = data(800)
    m = RandomForestRegressor(10, max_leaf_nodes=16, random_state=0).fit(X, y)
    assert max(m.tree_leaf_counts()) <= 16
    full = RandomForestRegressor(10, random_state=0).fit(X, y)
    half = RandomForestRegressor(10, max_samples=0.25, random_state=0).fit(X, y)
    assert sum(half.tree_leaf_counts()) < sum(full.tree_leaf_counts())
    with pytest.raises(ValueError):
        RandomForestRegressor(10, max_samples=0.5, bootstrap=False).fit(X, y)


def test_pipelines_cross_validation_and_pickling():
    X, y = data()
    pipe = make_pipeline(StandardScaler(), RandomForestRegressor(20, random_state=0))
    scores = cross_val_score(pipe, X, y[:, 0], cv=3)
    assert scores.shape == (3,) and scores.min() > 0.5
    m = RandomForestRegressor(20, random_state=0).fit(X, y)
    back = pickle.loads(pickle.dumps(m))
    np.testing.assert_array_equal(back.predict(X), m.predict(X))
    assert back.get_params() == m.get_params()
    np.testing.assert_allclose(m.feature_importances_.sum(), 1.0)
    assert m.n_features_in_ == 5 and m.n_outputs_ == 2


def test_files_are_those_of_the_command_line(tmp_path, cli):
    X, y = data(200, p=3, k=1)
    csv = tmp_path / "train.csv"
    header = "x0,x1,x2,y0"
    np.savetxt(csv, np.column_stack([X, y]), delimiter=",", header=header, comments="")
    model = tmp_path / "cli.bin"
    subprocess.run(
        [cli, "forest", "fit", "--csv", str(csv), "--targets", "y0", "--trees", "10", "--out", str(model)],
        check=True,
        capture_output=True,
    )
    loaded = RandomForestRegressor.load(model)
    assert loaded.n_features_in_ == 3 and loaded.n_estimators == 10
    pred = loaded.predict(X)
    assert pred.shape == (200,)
    # And ours is read back by the command line.
    ours = tmp_path / "ours.bin"
    RandomForestRegressor(10, random_state=0).fit(X, y[:, 0]).save(ours)
    info = subprocess.run([cli, "forest", "info", str(ours)], check=True, capture_output=True, text=True)
    assert "10" in info.stdout


def test_bad_input_raises_the_documented_errors():
    X, y = data()
    m = RandomForestRegressor(5)
    with pytest.raises(NotFittedError):
        m.predict(X)
    m.fit(X, y)
    bad = X.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        m.predict(bad)
    bad[0, 0] = np.inf
    with pytest.raises(ValueError, match="infinity"):
        m.predict(bad)
    with pytest.raises(ValueError, match="features"):
        m.predict(X[:, :3])
    with pytest.raises(ValueError):
        m.predict(np.empty((0, 5)))
    with pytest.raises(ValueError):
        RandomForestRegressor(5).fit(np.array([["a", "b"]] * 4, dtype=object), np.zeros(4))
    with pytest.raises(ValueError):
        RandomForestRegressor(5).fit(X, y[:10])
    with pytest.raises(ValueError):
        RandomForestRegressor(0).fit(X, y)
    with pytest.raises(TypeError):
        RandomForestRegressor(max_depth=2.5).fit(X, y)
    with pytest.raises(ValueError):
        RandomForestRegressor(max_features="cube").fit(X, y)
    from dexmanip import _native

    good = m.__getstate__()["_forest_bytes"]
    for damaged in (b"", good[:20], good[:-1] + bytes([good[-1] ^ 1]), b"garbage" * 9):
        with pytest.raises(ValueError):
            _native.Forest.from_bytes(damaged)
    state = m.__getstate__()
    state["_forest_bytes"] = good[:-1] + bytes([good[-1] ^ 1])
    with pytest.raises(ValueError):
        RandomForestRegressor().__setstate__(state)
