"""The spring energy model of an underactuated, tendon-driven hand (Eq. 5, 8, 9 of the paper).

``HandModel.model_o()`` is the Yale OpenHand Model O; ``HandModel.from_json(text)`` reads a hand
from a model file (``docs/model.md``). ``Grasp.for_triangle(model, sides)`` holds an object of
contact triangle ``sides`` (m) at equilibrium; ``grasp.step(delta)`` applies an actuation step;
``grasp.validity()`` reports the checks; ``grasp.transition_map()`` is the exact map dX/da.
``collect(pairs, triangles, seed)`` collects action-reaction pairs into numpy arrays -- the same
numbers as ``dexmanip collect``.

Bad input raises ``ValueError``; a grasp that cannot be formed or is lost raises
``dexmanip.DexmanipError`` with the reason.
"""

import numpy as np

from ._native import Grasp, HandModel
from ._native import collect as _collect

__all__ = ["HandModel", "Grasp", "collect"]


def collect(pairs, triangles, seed, *, rule="paper", model=None):
    """Collects ``pairs`` action-reaction pairs over ``triangles`` random contact triangles,
    seeded, under validity rule ``rule`` (``"paper"`` or ``"physical"``), on ``model`` (default
    the Model O).

    Returns ``(features, targets, triangle_ids, report)``: float64 arrays of shape (n, 18) and
    (n, 3), a uint32 array of shape (n,), and the collection report (a dict). The interpreter is
    released while the pairs are collected."""
    for name, v in (("pairs", pairs), ("triangles", triangles), ("seed", seed)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise ValueError(f"{name} must be a non-negative integer, got {v!r}")
    return _collect(int(pairs), int(triangles), int(seed), rule=rule, model=model)
