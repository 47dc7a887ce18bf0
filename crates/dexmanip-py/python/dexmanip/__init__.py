"""dexmanip: learning dexterous in-hand manipulation for underactuated hands, from Rust.

Modules:

- :mod:`dexmanip.forest` -- ``RandomForestRegressor``, a scikit-learn estimator over the
  ``forest`` crate (same semantics, much faster).
- :mod:`dexmanip.grasp` -- the grasp frame of three contacts, the contact triangle, POM
  transforms.
- :mod:`dexmanip.energy` -- the spring energy model of an underactuated hand (the Yale OpenHand
  Model O and hands from JSON files), equilibria, validity, the exact transition map and data
  collection into numpy arrays.
- :mod:`dexmanip.control` -- Alg. 1 (``PomController``) over Python hands and trackers or the
  simulated Model O, and the paper's experiments.

Units are SI (metres, radians, seconds); poses are 4 x 4 homogeneous matrices in the palm frame.
"""

from ._native import DexmanipError, __version__

__all__ = ["DexmanipError", "__version__", "control", "energy", "forest", "grasp"]


def __getattr__(name):
    # Submodules load on first use (dexmanip.forest imports scikit-learn).
    if name in ("control", "energy", "forest", "grasp"):
        import importlib

        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module 'dexmanip' has no attribute {name!r}")
