"""scikit-learn peer of the `forest` crate.

Reads one JSON document on stdin and writes one on stdout. Matrices travel as raw little-endian
float64 files (row-major) named in the JSON, so both sides see exactly the same numbers.

Input keys:
  train_x, train_y, test_x: paths; n_train, n_test, n_features, n_outputs: shapes
  model: "forest" (RandomForestRegressor) or "tree" (DecisionTreeRegressor)
  params: n_estimators, max_depth (null: unlimited), min_samples_leaf, bootstrap, random_state,
          n_jobs, max_samples (int, float or null), max_leaf_nodes (int or null)
  pred_out: path where the test predictions are written (float64, row-major)
  bench: optional {"single_rows": N, "batch_rows": M} to time predict on one row (N calls) and a
         batch (the first M test rows, n_jobs=1), and measure the fitted model's memory

Output keys: fit_s, importances (feature_importances_), leaves (each tree's leaf count), and with
bench: single_median_s, single_p99_s, batch_rows_per_s, model_bytes.
"""

import json
import sys
import time

import numpy as np
from sklearn.ensemble import RandomForestRegressor
from sklearn.tree import DecisionTreeRegressor


def load(path, rows, cols):
    return np.fromfile(path, dtype="<f8").reshape(rows, cols)


def model_bytes(model):
    """Bytes of the fitted trees' node and value arrays (the bulk of the model in memory)."""
    trees = model.estimators_ if hasattr(model, "estimators_") else [model]
    total = 0
    for t in trees:
        state = t.tree_.__getstate__()
        total += state["nodes"].nbytes + state["values"].nbytes
    return total


def main():
    req = json.load(sys.stdin)
    nf, k = req["n_features"], req["n_outputs"]
    x = load(req["train_x"], req["n_train"], nf)
    y = load(req["train_y"], req["n_train"], k)
    xt = load(req["test_x"], req["n_test"], nf)
    p = req["params"]
    if req["model"] == "tree":
        model = DecisionTreeRegressor(
            max_depth=p.get("max_depth"),
            min_samples_leaf=p.get("min_samples_leaf", 1),
            max_leaf_nodes=p.get("max_leaf_nodes"),
            random_state=p.get("random_state", 0),
        )
    else:
        model = RandomForestRegressor(
            n_estimators=p["n_estimators"],
            max_depth=p.get("max_depth"),
            min_samples_leaf=p.get("min_samples_leaf", 1),
            max_features=1.0,
            bootstrap=p.get("bootstrap", True),
            max_samples=p.get("max_samples"),
            max_leaf_nodes=p.get("max_leaf_nodes"),
            random_state=p.get("random_state", 0),
            n_jobs=p.get("n_jobs", 1),
        )
    t = time.perf_counter()
    model.fit(x, y if k > 1 else y.ravel())
    out = {"fit_s": time.perf_counter() - t, "importances": model.feature_importances_.tolist()}
    trees = model.estimators_ if hasattr(model, "estimators_") else [model]
    out["leaves"] = [int(t.get_n_leaves()) for t in trees]
    if hasattr(model, "n_jobs"):
        model.n_jobs = 1
    pred = model.predict(xt).reshape(req["n_test"], k)
    np.ascontiguousarray(pred, dtype="<f8").tofile(req["pred_out"])
    bench = req.get("bench")
    if bench:
        lat = []
        for i in range(bench["single_rows"]):
            row = xt[i % req["n_test"]][None, :]
            t = time.perf_counter()
            model.predict(row)
            lat.append(time.perf_counter() - t)
        lat.sort()
        out["single_median_s"] = lat[len(lat) // 2]
        out["single_p99_s"] = lat[min(len(lat) - 1, (len(lat) * 99) // 100)]
        m = min(bench["batch_rows"], req["n_test"])
        t = time.perf_counter()
        model.predict(xt[:m])
        out["batch_rows_per_s"] = m / (time.perf_counter() - t)
        out["model_bytes"] = model_bytes(model)
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
