"""``RandomForestRegressor``: scikit-learn's estimator API over the ``forest`` crate.

Swap it for scikit-learn's in one line::

    from dexmanip.forest import RandomForestRegressor   # instead of sklearn.ensemble's

The parameters have scikit-learn's names and meaning: ``n_estimators``, ``max_depth``,
``min_samples_split``, ``min_samples_leaf`` (ints or fractions), ``max_features`` (1.0, "sqrt",
"log2", None, an int or a fraction), ``bootstrap``, ``max_samples``, ``max_leaf_nodes`` (best-first
growth), ``random_state`` and ``n_jobs``. The same ``random_state`` gives the same forest on any
number of jobs. ``fit`` and batch ``predict`` run with the interpreter released.

Differences from scikit-learn, by design: the trees are grown by the Rust code, so a forest does
not equal scikit-learn's tree for tree (the seeds' streams differ) -- it matches it in accuracy
(``tests/peers``); ``criterion`` is always squared error; there is no ``sample_weight``,
``oob_score``, ``warm_start`` or ``ccp_alpha``. Pickling goes through the checksummed model bytes,
and :meth:`RandomForestRegressor.save` / :meth:`RandomForestRegressor.load` read and write the
files ``dexmanip forest fit`` writes.
"""

import math
import numbers
import os

import numpy as np

try:
    from sklearn.base import BaseEstimator, RegressorMixin
    from sklearn.exceptions import NotFittedError
    from sklearn.utils import check_random_state
    from sklearn.utils.validation import validate_data
except ImportError as e:  # pragma: no cover - scikit-learn is a dependency of this module
    raise ImportError(
        "dexmanip.forest.RandomForestRegressor is a scikit-learn estimator: "
        "pip install scikit-learn (or dexmanip[sklearn])"
    ) from e

from . import _native

__all__ = ["RandomForestRegressor", "NotFittedError"]

_MAX_SEED = np.iinfo(np.int64).max


def _count_or_fraction(name, value, n, minimum):
    """scikit-learn's int-or-float parameters: an int >= minimum, or a float in (0, 1] of n."""
    if isinstance(value, bool):
        raise TypeError(f"{name} must be an int or a float, got {value!r}")
    if isinstance(value, numbers.Integral):
        if value < minimum:
            raise ValueError(f"The '{name}' parameter must be an int >= {minimum}, got {value}.")
        return int(value)
    if isinstance(value, numbers.Real):
        if not 0.0 < value <= 1.0:
            raise ValueError(f"The '{name}' parameter must be a float in (0.0, 1.0], got {value}.")
        return max(minimum, int(math.ceil(value * n)))
    raise TypeError(f"{name} must be an int or a float, got {value!r}")


def _n_threads(n_jobs):
    """scikit-learn's n_jobs: None means 1, -1 every core, -2 every core but one."""
    if n_jobs is None:
        return 1
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, numbers.Integral) or n_jobs == 0:
        raise ValueError(f"n_jobs must be None or a non-zero int, got {n_jobs!r}")
    cpus = os.cpu_count() or 1
    return int(n_jobs) if n_jobs > 0 else max(1, cpus + 1 + int(n_jobs))


class RandomForestRegressor(RegressorMixin, BaseEstimator):
    """A random forest regressor (multi-output), scikit-learn compatible.

    Attributes after ``fit``: ``n_features_in_``, ``feature_names_in_`` (for a DataFrame),
    ``n_outputs_``, ``feature_importances_``.
    """

    def __init__(
        self,
        n_estimators=100,
        *,
        max_depth=None,
        min_samples_split=2,
        min_samples_leaf=1,
        max_features=1.0,
        bootstrap=True,
        max_samples=None,
        max_leaf_nodes=None,
        random_state=None,
        n_jobs=None,
    ):
        self.n_estimators = n_estimators
        self.max_depth = max_depth
        self.min_samples_split = min_samples_split
        self.min_samples_leaf = min_samples_leaf
        self.max_features = max_features
        self.bootstrap = bootstrap
        self.max_samples = max_samples
        self.max_leaf_nodes = max_leaf_nodes
        self.random_state = random_state
        self.n_jobs = n_jobs

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        tags.input_tags.allow_nan = False
        return tags

    def _check_params(self, n_rows):
        def positive_int(name, v, allow_none):
            if v is None and allow_none:
                return None
            if isinstance(v, bool) or not isinstance(v, numbers.Integral):
                raise TypeError(f"The '{name}' parameter must be an int, got {v!r}.")
            if v < 1:
                raise ValueError(f"The '{name}' parameter must be an int >= 1, got {v}.")
            return int(v)

        n_estimators = positive_int("n_estimators", self.n_estimators, False)
        max_depth = positive_int("max_depth", self.max_depth, True)
        max_leaf_nodes = self.max_leaf_nodes
        if max_leaf_nodes is not None:
            max_leaf_nodes = positive_int("max_leaf_nodes", max_leaf_nodes, False)
            if max_leaf_nodes < 2:
                raise ValueError(
                    f"The 'max_leaf_nodes' parameter must be an int >= 2 or None, got {max_leaf_nodes}."
                )
        split = _count_or_fraction("min_samples_split", self.min_samples_split, n_rows, 2)
        leaf = _count_or_fraction("min_samples_leaf", self.min_samples_leaf, n_rows, 1)
        if not isinstance(self.bootstrap, (bool, np.bool_)):
            raise TypeError(f"The 'bootstrap' parameter must be a bool, got {self.bootstrap!r}.")
        if self.max_samples is not None and not self.bootstrap:
            raise ValueError(
                "`max_sample` cannot be set if `bootstrap=False`. Either switch to "
                "`bootstrap=True` or set `max_sample=None`."
            )
        rng = check_random_state(self.random_state)
        seed = int(rng.randint(_MAX_SEED, dtype=np.int64))
        return dict(
            n_estimators=n_estimators,
            max_depth=max_depth,
            min_samples_split=split,
            min_samples_leaf=leaf,
            max_features=self.max_features,
            bootstrap=bool(self.bootstrap),
            max_samples=self.max_samples,
            max_leaf_nodes=max_leaf_nodes,
            seed=seed,
            n_threads=_n_threads(self.n_jobs),
        )

    def fit(self, X, y):
        """Fits the forest on ``X`` (n x p) and ``y`` (n, or n x k). Returns ``self``."""
        X, y = validate_data(
            self,
            X,
            y,
            multi_output=True,
            y_numeric=True,
            dtype=np.float64,
            order="C",
            accept_sparse=False,
        )
        y = np.asarray(y, dtype=np.float64)
        self._y_1d = y.ndim == 1
        y2 = np.ascontiguousarray(y.reshape(-1, 1) if y.ndim == 1 else y)
        params = self._check_params(X.shape[0])
        self._forest = _native.Forest.fit(X, y2, **params)
        self.n_outputs_ = y2.shape[1]
        return self

    def __sklearn_is_fitted__(self):
        return getattr(self, "_forest", None) is not None

    def _fitted(self):
        forest = getattr(self, "_forest", None)
        if forest is None:
            raise NotFittedError(
                f"This {type(self).__name__} instance is not fitted yet. Call 'fit' with "
                "appropriate arguments before using this estimator."
            )
        return forest

    def predict(self, X):
        """Predicts ``X`` (n x p): an array of n (single output) or n x k."""
        forest = self._fitted()
        if (
            type(X) is np.ndarray
            and X.dtype == np.float64
            and X.ndim == 2
            and X.flags.c_contiguous
            and X.shape[1] == self.n_features_in_
            and X.shape[0] > 0
            and not hasattr(self, "feature_names_in_")
        ):
            # The fast path: a float64 C-ordered array of the right width, checked by the Rust
            # code (a NaN or infinity is a ValueError there).
            y = forest.predict(X)
        else:
            X = validate_data(self, X, reset=False, dtype=np.float64, order="C", accept_sparse=False)
            y = forest.predict(X)
        return y[:, 0] if self._y_1d else y

    def predict_into(self, row, out):
        """Predicts one row (1-D float64, length p) into ``out`` (1-D float64, length k), with
        nothing allocated: the call for control loops."""
        self._fitted().predict_into(row, out)

    @property
    def feature_importances_(self):
        """The impurity-based feature importances (they sum to 1)."""
        return self._fitted().feature_importances()

    @property
    def n_trees_(self):
        """The number of fitted trees."""
        return self._fitted().n_trees

    def tree_leaf_counts(self):
        """Leaves per tree (at most ``max_leaf_nodes`` each when it is set)."""
        return self._fitted().tree_leaf_counts()

    def __getstate__(self):
        # A copy: scikit-learn may hand back the instance's own __dict__.
        state = dict(super().__getstate__())
        forest = state.pop("_forest", None)
        if forest is not None:
            state["_forest_bytes"] = forest.to_bytes()
        return state

    def __setstate__(self, state):
        data = state.pop("_forest_bytes", None)
        super().__setstate__(state)
        if data is not None:
            self._forest = _native.Forest.from_bytes(data)

    def save(self, path):
        """Writes the model file (the format ``dexmanip forest fit`` writes), atomically."""
        self._fitted().save(os.fspath(path))

    @classmethod
    def load(cls, path):
        """A fitted estimator from a model file (``dexmanip forest fit --out``). Its parameters
        are the defaults but ``n_estimators``; it predicts as the saved forest does."""
        forest = _native.Forest.load(os.fspath(path))
        est = cls(n_estimators=forest.n_trees)
        est._forest = forest
        est.n_features_in_ = forest.n_features
        est.n_outputs_ = forest.n_outputs
        est._y_1d = forest.n_outputs == 1
        return est
