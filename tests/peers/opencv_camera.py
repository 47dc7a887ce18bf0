"""Peer for tag-tracker's camera model and tag poses: OpenCV (opencv-python-headless).

stdin:  {"cameras": [{"K": [[..]x3], "dist": [k1, k2, p1, p2, k3]}],
         "project": [{"camera": c, "points": [[x, y, z], ...]}],       # camera frame, m
         "pnp": [{"camera": c, "size": s, "corners": [[u, v] x4]}]}      # AprilTag order
stdout: {"project": [[[u, v], ...]],
         "pnp": [{"ippe": {"rvec", "tvec"}, "ippe_exact": {...}, "lm": {...}}]}

For the poses the corners are passed in OpenCV's SOLVEPNP_IPPE_SQUARE order (top-left, top-right,
bottom-right, bottom-left) with its object points. "ippe" is solvePnP with the distortion given
to it (OpenCV undistorts the corners with its default 5 iterations); "ippe_exact" undistorts them
first with undistortPointsIter to 1e-15 and solves in normalised coordinates; "lm" refines
"ippe_exact" with solvePnPRefineLM on the distorted corners.
"""
import json
import sys

import cv2
import numpy as np

doc = json.load(sys.stdin)
cams = [(np.asarray(c["K"], dtype=np.float64), np.asarray(c["dist"], dtype=np.float64)) for c in doc["cameras"]]
out = {"project": [], "pnp": []}
zero = np.zeros(3)
for job in doc.get("project", []):
    K, D = cams[job["camera"]]
    pts = np.asarray(job["points"], dtype=np.float64).reshape(-1, 1, 3)
    img, _ = cv2.projectPoints(pts, zero, zero, K, D)
    out["project"].append(img.reshape(-1, 2).tolist())


def pose(rvec, tvec):
    return {"rvec": np.asarray(rvec).ravel().tolist(), "tvec": np.asarray(tvec).ravel().tolist()}


for job in doc.get("pnp", []):
    K, D = cams[job["camera"]]
    s = job["size"]
    obj = np.array([[-s / 2, s / 2, 0], [s / 2, s / 2, 0], [s / 2, -s / 2, 0], [-s / 2, -s / 2, 0]], dtype=np.float64)
    c = np.asarray(job["corners"], dtype=np.float64)
    img = c[[3, 2, 1, 0]].reshape(-1, 1, 2)
    ok, rvec, tvec = cv2.solvePnP(obj, img, K, D, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-15)
    und = cv2.undistortPointsIter(img, K, D, None, None, crit)
    ok2, rvec2, tvec2 = cv2.solvePnP(obj, und, np.eye(3), None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    r3, t3 = cv2.solvePnPRefineLM(obj, img, K, D, rvec2.copy(), tvec2.copy(),
                                  (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-14))
    out["pnp"].append({"ok": bool(ok and ok2), "ippe": pose(rvec, tvec), "ippe_exact": pose(rvec2, tvec2), "lm": pose(r3, t3)})
sys.stdout.write(json.dumps(out))
sys.stdout.flush()
