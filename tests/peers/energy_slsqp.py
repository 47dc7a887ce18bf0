"""Peer of underactuated-energy: solves the exported equilibrium problems with scipy's SLSQP.

Reads {"mode": "check" | "bench", "repeats": int, "problems": [...]} (schema in docs/model.md) on
stdin; writes {"results": [{"q", "success", "nit", "valid", "failure", "seconds"}]} on stdout.
The kinematics, energy, constraints and validity checks are re-implemented here from the model
file (and, for a model with "object_normals", the problem's start grasp) alone, independently of
the Rust code.
"""
import json
import math
import sys
import time

import numpy as np
from scipy.optimize import minimize

PAIRS = [(0, 1), (1, 2), (2, 0)]


class Hand:
    def __init__(self, spec):
        self.fingers = []
        for f in spec["fingers"]:
            az = f["closing_azimuth"]
            x = np.array([-math.cos(az), -math.sin(az), 0.0])
            z = np.array([0.0, 0.0, 1.0])
            y = np.cross(z, x)
            self.fingers.append(dict(
                base=np.array(f["base"], dtype=float), x=x, z=z, axis=-y,
                links=np.array([j["link_length"] for j in f["joints"]]),
                k=np.array([j["stiffness"] for j in f["joints"]]),
                rest=np.array([j.get("rest_angle", 0.0) for j in f["joints"]]),
                r=np.array([j["pulley_radius"] for j in f["joints"]]),
                lo=np.array([j["lower"] for j in f["joints"]]),
                hi=np.array([j["upper"] for j in f["joints"]]),
                tip=np.array(f.get("tip_offset", [0.0, 0.0])),
                psi=f.get("contact_normal_angle", 0.0),
                ra=f["actuator_radius"]))
        self.sizes = [len(f["links"]) for f in self.fingers]
        self.offsets = np.concatenate([[0], np.cumsum(self.sizes)]).astype(int)
        self.k = np.concatenate([f["k"] for f in self.fingers])
        self.rest = np.concatenate([f["rest"] for f in self.fingers])
        self.lo = np.concatenate([f["lo"] for f in self.fingers])
        self.hi = np.concatenate([f["hi"] for f in self.fingers])

    def finger(self, i, th):
        f = self.fingers[i]
        pos = f["base"].copy()
        phi = 0.0
        pivots = []
        d = f["x"]
        for j, t in enumerate(th):
            phi += t
            pivots.append(pos.copy())
            d = math.cos(phi) * f["x"] + math.sin(phi) * f["z"]
            pos = pos + f["links"][j] * d
        n = -math.sin(phi) * f["x"] + math.cos(phi) * f["z"]
        tip = pos + f["tip"][0] * d + f["tip"][1] * n
        normal = math.cos(f["psi"]) * d + math.sin(f["psi"]) * n
        jac = np.stack([np.cross(f["axis"], tip - p) for p in pivots], axis=1)
        return tip, jac, normal

    def split(self, q):
        return [q[self.offsets[i]:self.offsets[i + 1]] for i in range(3)]

    def energy(self, q):
        return 0.5 * float(np.sum(self.k * (q - self.rest) ** 2))

    def grad(self, q):
        return self.k * (q - self.rest)

    def constraints(self, q, a, t):
        """h(q) (6) and its Jacobian (6 x n)."""
        n = len(q)
        h = np.zeros(6)
        J = np.zeros((6, n))
        kin = [self.finger(i, th) for i, th in enumerate(self.split(q))]
        for i, f in enumerate(self.fingers):
            o = self.offsets[i]
            h[i] = float(f["r"] @ q[o:o + len(f["r"])]) - f["ra"] * a[i]
            J[i, o:o + len(f["r"])] = f["r"]
        for k, (i, j) in enumerate(PAIRS):
            d = kin[i][0] - kin[j][0]
            L = np.linalg.norm(d)
            e = d / L
            h[3 + k] = L - t[k]
            J[3 + k, self.offsets[i]:self.offsets[i + 1]] += e @ kin[i][1]
            J[3 + k, self.offsets[j]:self.offsets[j + 1]] -= e @ kin[j][1]
        return h, J, kin


def taut_tendons(hand, q, a, t, prob):
    """Which tendons are taut: all unless slack-able, else those whose constraint is active."""
    if not prob.get("slack_tendons", False):
        return [True, True, True]
    h, _, _ = hand.constraints(q, a, t)
    return [bool(abs(h[i]) <= 1e-8) for i in range(3)]


def grasp_rotation(p):
    """The rotation of the grasp frame (Eq. 7) of contacts p1, p2, p3: columns g_x, g_y, g_z."""
    gx = (p[1] - p[0]) / np.linalg.norm(p[1] - p[0])
    gz = np.cross(p[2] - p[1], gx)
    gz /= np.linalg.norm(gz)
    return np.stack([gx, np.cross(gz, gx), gz], axis=1)


def contact_normals(hand, q, prob):
    """The normals of the checks at q: the fingertips' or, with "object_normals", the object's:
    the start grasp's fingertip normals projected onto its contact plane, carried with the grasp
    frame to q."""
    kin = [hand.finger(i, th) for i, th in enumerate(hand.split(q))]
    if not prob["model"].get("object_normals", False):
        return [k[2] for k in kin]
    start = np.array(prob["start"])
    k0 = [hand.finger(i, th) for i, th in enumerate(hand.split(start))]
    r0 = grasp_rotation([k[0] for k in k0])
    r = grasp_rotation([k[0] for k in kin])
    out = []
    for k in k0:
        local = r0.T @ k[2]
        local[2] = 0.0
        out.append(r @ (local / np.linalg.norm(local)))
    return out


def validity(hand, q, a, t, prob):
    h, J_all, kin = hand.constraints(q, a, t)
    normals = contact_normals(hand, q, prob)
    taut = taut_tendons(hand, q, a, t, prob)
    rows = [i for i in range(3) if taut[i]] + [3, 4, 5]
    J = J_all[rows]
    g = hand.grad(q)
    mu_active, *_ = np.linalg.lstsq(J.T, g, rcond=None)
    nt = sum(taut)
    tau = np.zeros(3)
    tau[[i for i in range(3) if taut[i]]] = mu_active[:nt]
    lam = mu_active[nt:]
    Jn = J / np.linalg.norm(J, axis=1, keepdims=True)
    cond = np.linalg.cond(Jn)
    if not cond <= prob["max_condition"]:
        return False, "IllConditioned"
    if any(taut[i] and tau[i] < 0.0 for i in range(3)):
        return False, "NegativeTension"
    for i in range(3):
        if not kin[i][0][2] >= prob["min_height"]:
            return False, "BelowPalm"
    forces = [np.zeros(3) for _ in range(3)]
    for k, (i, j) in enumerate(PAIRS):
        e = (kin[i][0] - kin[j][0]) / np.linalg.norm(kin[i][0] - kin[j][0])
        forces[i] -= lam[k] * e
        forces[j] += lam[k] * e
    max_angle = math.atan(prob["friction"])
    for i in range(3):
        fn = float(forces[i] @ normals[i])
        if not fn > 0.0:
            return False, "NotPressing"
        ang = math.acos(max(-1.0, min(1.0, fn / np.linalg.norm(forces[i]))))
        if not ang <= max_angle:
            return False, "OutsideFrictionCone"
    n = len(q)
    m = len(rows)
    if n > m:
        # Hessian of the Lagrangian W = K - sum lam_k hess(g_k), by central differences of the
        # analytic constraint gradients; reduced on the null space of J.
        W = np.diag(hand.k)
        step = 1e-6
        for c in range(n):
            dq = np.zeros(n)
            dq[c] = step
            _, Jp, _ = hand.constraints(q + dq, a, t)
            _, Jm, _ = hand.constraints(q - dq, a, t)
            dJ = (Jp - Jm) / (2 * step)
            W[:, c] -= lam @ dJ[3:, :]
        W = 0.5 * (W + W.T)
        _, s, vt = np.linalg.svd(J)
        Z = vt[m:].T
        emin = np.min(np.linalg.eigvalsh(Z.T @ W @ Z))
        if not emin > 0.0:
            return False, "NotStable"
    return True, None


def solve(prob):
    hand = Hand(prob["model"])
    a = np.array(prob["actuation"])
    t = np.array(prob["triangle"])
    x0 = np.array(prob["start"])
    if prob.get("slack_tendons", False):
        # Slack-able tendons: c_i(q) >= 0 (the finger at least as flexed as the tendon demands).
        cons = [{
            "type": "ineq",
            "fun": lambda q: hand.constraints(q, a, t)[0][:3],
            "jac": lambda q: hand.constraints(q, a, t)[1][:3],
        }, {
            "type": "eq",
            "fun": lambda q: hand.constraints(q, a, t)[0][3:],
            "jac": lambda q: hand.constraints(q, a, t)[1][3:],
        }]
    else:
        cons = [{
            "type": "eq",
            "fun": lambda q: hand.constraints(q, a, t)[0],
            "jac": lambda q: hand.constraints(q, a, t)[1],
        }]
    bounds = list(zip(hand.lo, hand.hi))
    # Square problems are decided by the constraints alone; problems with freedom need a tight
    # ftol for SLSQP to reach the energy minimum to 1e-6 rad.
    ftol = 1e-13 if len(x0) == 6 and not prob.get("slack_tendons", False) else 1e-16
    start = time.perf_counter()
    res = minimize(hand.energy, x0, jac=hand.grad, method="SLSQP", bounds=bounds,
                   constraints=cons, options={"ftol": ftol, "maxiter": 1000})
    seconds = time.perf_counter() - start
    return hand, res, seconds


def main():
    doc = json.load(sys.stdin)
    mode = doc.get("mode", "check")
    repeats = int(doc.get("repeats", 1))
    results = []
    for prob in doc["problems"]:
        times = []
        for _ in range(repeats):
            hand, res, seconds = solve(prob)
            times.append(seconds)
        q = res.x
        out = {"q": q.tolist(), "success": bool(res.success), "nit": int(res.nit),
               "seconds": float(np.median(times))}
        if mode == "check":
            a = np.array(prob["actuation"])
            t = np.array(prob["triangle"])
            h = hand.constraints(q, a, t)[0]
            taut = taut_tendons(hand, q, a, t, prob)
            # Equalities (taut tendons, the triangle) exactly; slack tendons only as c >= 0.
            out["residual"] = float(max([abs(h[i]) if taut[i] else max(0.0, -h[i]) for i in range(3)]
                                        + [abs(v) for v in h[3:]]))
            out["taut"] = taut
            out["valid"], out["failure"] = validity(hand, q, a, t, prob)
        results.append(out)
    json.dump({"results": results}, sys.stdout)


if __name__ == "__main__":
    main()
