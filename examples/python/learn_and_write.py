"""The paper's pipeline from Python, in the order of a notebook: collect action-reaction pairs
from the energy model, fit a forest (ours, scikit-learn's API), check it with scikit-learn's
cross-validation, train the learned map, and close Alg. 1's loop with it -- on the native
simulated Model O and on a hand written in Python.

    pip install ./crates/dexmanip-py scikit-learn
    python examples/python/learn_and_write.py
"""

import numpy as np
from sklearn.model_selection import cross_val_score

from dexmanip import control, energy
from dexmanip.forest import RandomForestRegressor

# 1. Pairs from the spring energy model of the Model O (Sec. IV-A), under the paper's rule.
X, y, triangles, report = energy.collect(5800, 100, seed=1, rule="paper")
print(f"collected {X.shape[0]} pairs over {report['triangles']} triangles")

# 2. A forest with scikit-learn's API: drop-in for sklearn.ensemble.RandomForestRegressor.
forest = RandomForestRegressor(n_estimators=50, max_depth=30, random_state=0, n_jobs=2)
r2 = cross_val_score(forest, X, y, cv=3)
print(f"3-fold R2 of the inverse map: {r2.mean():.3f} (the paper: 0.965 at 29,000 pairs)")

# 3. The learned map (it honours the requested step) and Alg. 1 on the simulated hand.
learned = control.LearnedMap.train(X, y, n_estimators=50, seed=0, rule="paper")
sim = control.Simulation([0.073, 0.052, 0.073], pom_height=0.05, rule="paper")
goal = np.array(sim.start_pom) + [0.004, -0.002, 0.0]
outcome = control.PomController(sim, sim, learned, tolerance=1e-3).reach(goal)
print(f"native hand: {outcome['termination']} in {outcome['iterations']} iterations, "
      f"error {outcome['error'] * 1e3:.2f} mm")


# 4. The same loop with a hand written in Python (here over the same simulation).
class MyHand(control.SimulatedHand):
    def execute(self, step):
        super().execute(step)  # a real hand would send `step` to its servos here


sim.reset()
mine = control.PomController(MyHand(sim), control.SimulatedTracker(sim), learned, tolerance=1e-3)
outcome = mine.reach(goal)
print(f"Python hand: {outcome['termination']} in {outcome['iterations']} iterations, "
      f"error {outcome['error'] * 1e3:.2f} mm")

# 5. The letters of the handwriting task, the same records as `dexmanip write --json`.
for letter in control.write_text("C", learned, rule="paper"):
    print(f"letter {letter['letter']}: reached {letter['reached']}, "
          f"mean waypoint error {letter['error_mean'] * 1e3:.2f} mm")
