"""OpenCV's findChessboardCorners + cornerSubPix + calibrateCamera on the images seagrasp
calibrated, side by side with seagrasp's numbers (see calibrate.sh)."""
import glob
import json
import os
import sys
import time

import cv2
import numpy as np

img_dir, sg_json, sg_report = sys.argv[1:4]
board = json.load(open(os.path.join(img_dir, "board.json")))
cols, rows, square = board["cols"], board["rows"], board["square_m"]
truth = json.load(open(os.path.join(img_dir, "truth.json")))["camera"]
sg = json.load(open(sg_json))
report = json.load(open(sg_report))["calibration"]

objp = np.zeros((cols * rows, 3), np.float32)
objp[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square
paths = sorted(glob.glob(os.path.join(img_dir, "*.png")))
images = [cv2.imread(p, cv2.IMREAD_GRAYSCALE) for p in paths]
h, w = images[0].shape

# OpenCV as its calibration tutorial runs it.
criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
t0 = time.perf_counter()
obj_pts, img_pts = [], []
for img in images:
    ok, corners = cv2.findChessboardCorners(img, (cols, rows), None)
    if ok:
        corners = cv2.cornerSubPix(img, corners, (11, 11), (-1, -1), criteria)
        obj_pts.append(objp)
        img_pts.append(corners)
t_detect = time.perf_counter() - t0
t0 = time.perf_counter()
rms_cv, K, dist, _, _ = cv2.calibrateCamera(obj_pts, img_pts, (w, h), None, None)
t_cal = time.perf_counter() - t0

# OpenCV's calibrateCamera on seagrasp's corners: the same objective, so the same RMS.
obj2, img2 = [], []
for v in report["views"]:
    obj2.append(objp)
    img2.append(np.array([p for p, _ in v["residuals"]], np.float32).reshape(-1, 1, 2))
t0 = time.perf_counter()
rms_cv_sg, K2, dist2, _, _ = cv2.calibrateCamera(obj2, img2, (w, h), None, None)
t_cal2 = time.perf_counter() - t0

def row(name, fx, fy, cx, cy, d, rms):
    print(f"{name:<34} {fx:10.4f} {fy:10.4f} {cx:10.4f} {cy:10.4f}  "
          + " ".join(f"{x:9.6f}" for x in d) + f"  {rms:.5f}")

td = truth["distortion"]
ti = truth["intrinsics"]
print(f"{len(images)} images {w}x{h}, board {cols}x{rows}; OpenCV {cv2.__version__}")
print(f"{'':<34} {'fx':>10} {'fy':>10} {'cx':>10} {'cy':>10}  "
      f"{'k1':>9} {'k2':>9} {'p1':>9} {'p2':>9} {'k3':>9}  rms_px")
row("truth", ti["fx_px"], ti["fy_px"], ti["cx_px"], ti["cy_px"],
    [td["k1"], td["k2"], td["p1"], td["p2"], td["k3"]], 0.0)
row(f"seagrasp ({sg['views_used']} views)", sg["fx"], sg["fy"], sg["cx"], sg["cy"], sg["dist"], sg["rms_px"])
row(f"OpenCV ({len(obj_pts)} views)", K[0, 0], K[1, 1], K[0, 2], K[1, 2], dist.ravel()[:5], rms_cv)
row("OpenCV on seagrasp's corners", K2[0, 0], K2[1, 1], K2[0, 2], K2[1, 2], dist2.ravel()[:5], rms_cv_sg)
print()
rel = abs(sg["rms_px"] - rms_cv) / rms_cv
rel2 = abs(sg["rms_px"] - rms_cv_sg) / rms_cv_sg
print(f"RMS seagrasp {sg['rms_px']:.5f} px vs OpenCV {rms_cv:.5f} px (each with its own corners): "
      f"{100 * rel:.2f} % apart ({'within' if rel <= 0.01 else 'NOT within'} 1 %)")
print(f"RMS on the same corners: seagrasp {sg['rms_px']:.6f} vs OpenCV {rms_cv_sg:.6f} px: "
      f"{100 * rel2:.4f} % apart ({'within' if rel2 <= 0.01 else 'NOT within'} 1 %)")
ts = sg["time_s"]
print(f"time, calibration only ({len(obj_pts)} views): seagrasp {ts['calibrate_only']:.3f} s, "
      f"OpenCV {t_cal:.3f} s (on seagrasp's corners {t_cal2:.3f} s): ratio seagrasp/OpenCV "
      f"{ts['calibrate_only'] / t_cal:.2f}")
print(f"time, detection + calibration: seagrasp {ts['detect_and_calibrate']:.3f} s "
      f"(2 threads), OpenCV {t_detect + t_cal:.3f} s (detection {t_detect:.3f} s, 1 thread): "
      f"ratio {ts['detect_and_calibrate'] / (t_detect + t_cal):.2f}")
