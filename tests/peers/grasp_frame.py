"""Peer for the grasp frame: Eq. 7 frames, T and virtual radii computed with numpy.

stdin:  {"contacts": [[[x,y,z],[x,y,z],[x,y,z]], ...]}
stdout: {"frames": [{"origin": [..], "rotation": [[..],[..],[..]] (columns g_x g_y g_z as rows of R^T),
                     "triangle": [t12, t23, t31], "virtual_radius": r}, ...]}
"""
import json
import sys

import numpy as np

doc = json.load(sys.stdin)
out = []
for triple in doc["contacts"]:
    p1, p2, p3 = (np.asarray(p, dtype=np.float64) for p in triple)
    go = (p1 + p2 + p3) / 3.0
    gx = (p2 - p1) / np.linalg.norm(p2 - p1)
    z = np.cross(p3 - p2, gx)
    gz = z / np.linalg.norm(z)
    gy = np.cross(gz, gx)
    sides = np.array([np.linalg.norm(p2 - p1), np.linalg.norm(p3 - p2), np.linalg.norm(p1 - p3)])
    # Circumradius from the circumcentre (an independent route from abc/4K).
    a, b = p1 - p3, p2 - p3
    axb = np.cross(a, b)
    centre = np.cross(np.dot(a, a) * b - np.dot(b, b) * a, axb) / (2.0 * np.dot(axb, axb))
    out.append(
        {
            "origin": go.tolist(),
            "axes": [gx.tolist(), gy.tolist(), gz.tolist()],
            "triangle": sides.tolist(),
            "virtual_radius": float(np.linalg.norm(centre)),
        }
    )
json.dump({"frames": out}, sys.stdout)
