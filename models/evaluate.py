#!/usr/bin/env python3
"""mAP of seagrasp's detectors on a held-out rendered set, by an independent evaluator.

Renders a held-out set with `seagrasp sim dataset` (other seeds than training, higher
turbidity), runs each detector over every image with `seagrasp detect --min-score 0.001`
(seagrasp's own inference: the classical detector, and the ONNX model through tract), and
scores the detections with pycocotools' COCOeval against the set's labels converted to COCO.
With `--ultralytics`, Ultralytics' own `val` also scores the ONNX model (through onnxruntime,
on the same images and labels): a second evaluator and a second runtime.

    cargo build --release --features onnx
    /tmp/ulvenv/bin/pip install pycocotools          # (+ ultralytics onnxruntime for --ultralytics)
    python3 models/evaluate.py --seagrasp target/release/seagrasp --work /tmp/seagrasp-eval
"""

import argparse
import contextlib
import io
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
CLASSES = ["fish", "fish_skeleton"]


def coco_ground_truth(data: Path):
    """The YOLO labels of every image under data/images/{train,val} as a COCO dict, and the
    image files in the order `seagrasp detect` numbers them."""
    from PIL import Image

    files = []
    for split in ("train", "val"):
        d = data / "images" / split
        if d.is_dir():
            files.append(d)
    images, annotations = [], []
    order = []
    for d in files:
        for f in sorted(p for p in d.iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg")):
            order.append(f)
    for i, f in enumerate(order):
        w, h = Image.open(f).size
        images.append({"id": i, "file_name": str(f), "width": w, "height": h})
        lab = data / "labels" / f.parent.name / (f.stem + ".txt")
        if lab.exists():
            for line in lab.read_text().split("\n"):
                if not line.strip():
                    continue
                c, cx, cy, bw, bh = line.split()
                bw, bh = float(bw) * w, float(bh) * h
                x, y = float(cx) * w - bw / 2, float(cy) * h - bh / 2
                annotations.append({"id": len(annotations) + 1, "image_id": i, "category_id": int(c),
                                    "bbox": [x, y, bw, bh], "area": bw * bh, "iscrowd": 0})
    gt = {"images": images, "annotations": annotations,
          "categories": [{"id": i, "name": n} for i, n in enumerate(CLASSES)]}
    return gt, files


def coco_eval(gt: dict, results: list) -> dict:
    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval

    with contextlib.redirect_stdout(io.StringIO()):
        cg = COCO()
        cg.dataset = gt
        cg.createIndex()
        if not results:
            return {"map50": 0.0, "map50_95": 0.0, "ap50_per_class": [0.0, 0.0]}
        cd = cg.loadRes(results)
        ev = COCOeval(cg, cd, "bbox")
        ev.evaluate()
        ev.accumulate()
        ev.summarize()
        per_class = []
        for k in range(len(CLASSES)):
            p = ev.eval["precision"][0, :, k, 0, -1]  # IoU 0.5, all recalls, class k, all areas, 100 dets
            p = p[p > -1]
            per_class.append(float(p.mean()) if p.size else 0.0)
    return {"map50": float(ev.stats[1]), "map50_95": float(ev.stats[0]), "ap50_per_class": per_class}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seagrasp", required=True, help="a seagrasp binary built with --features onnx")
    ap.add_argument("--work", required=True)
    ap.add_argument("--model", default=str(HERE / "seagrasp-det.onnx"))
    ap.add_argument("--images", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=7, help="held-out seed (training used 1)")
    ap.add_argument("--turbidity-max", type=float, default=1.2, help="training drew up to 0.9")
    ap.add_argument("--close-fraction", type=float, default=0.0,
                    help="share of views stepped close to the object (sim dataset --close-fraction)")
    ap.add_argument("--ultralytics", action="store_true", help="also run Ultralytics' val on the ONNX model")
    ap.add_argument("--out", help="write the figures as JSON here")
    a = ap.parse_args()

    work = Path(a.work).resolve()
    work.mkdir(parents=True, exist_ok=True)
    data = work / "holdout"
    subprocess.run([a.seagrasp, "sim", "dataset", "--out", str(data), "--images", str(a.images), "--seed",
                    str(a.seed), "--turbidity-max", str(a.turbidity_max), "--val-fraction", "0.5",
                    "--close-fraction", str(a.close_fraction)],
                   check=True, stdout=subprocess.DEVNULL)
    gt, folders = coco_ground_truth(data)
    report = {"held_out": {"images": len(gt["images"]), "objects": len(gt["annotations"]), "seed": a.seed,
                           "turbidity_max": a.turbidity_max, "close_fraction": a.close_fraction},
              "detectors": {}}
    for spec in ("classical", f"onnx:{a.model}"):
        preds = work / ("preds-" + spec.split(":")[0] + ".json")
        out = subprocess.run([a.seagrasp, "detect", *map(str, folders), "--detector", spec, "--min-score", "0.001",
                              "--out", str(preds), "--json"], check=True, capture_output=True, text=True)
        summary = json.loads(out.stdout)
        got = json.loads(preds.read_text())
        by_name = {im["file_name"]: im["id"] for im in gt["images"]}
        results = []
        for r in got["results"]:
            r = dict(r)
            r["image_id"] = by_name[got["images"][r["image_id"]]["file_name"]]
            results.append(r)
        m = coco_eval(gt, results)
        # The per-frame cost at the detector's own threshold (what a mission pays); the run above
        # keeps every candidate down to 0.001 for the precision-recall curve.
        timing = subprocess.run([a.seagrasp, "detect", *map(str, folders), "--detector", spec, "--json"],
                                check=True, capture_output=True, text=True)
        m["ms_per_frame_median"] = json.loads(timing.stdout)["ms_per_frame_median"]
        del summary
        report["detectors"][spec.split(":")[0]] = m
    if a.ultralytics:
        os.environ.setdefault("YOLO_OFFLINE", "1")
        from ultralytics import YOLO

        yaml = work / "holdout-all.yaml"
        yaml.write_text(f"path: {data}\ntrain: images/train\nval: [images/train, images/val]\n"
                        f"names:\n  0: fish\n  1: fish_skeleton\n")
        recipe = json.loads(Path(a.model).with_suffix(".json").read_text()) \
            if Path(a.model).with_suffix(".json").exists() else {}
        imgsz = recipe.get("imgsz", recipe.get("train", {}).get("imgsz", 640))
        v = YOLO(a.model, task="detect").val(data=str(yaml), imgsz=imgsz, batch=1, device="cpu", plots=False,
                                             project=str(work), name="ultralytics-val", exist_ok=True, verbose=False)
        report["detectors"]["onnx"]["ultralytics_val"] = {"map50": float(v.box.map50), "map50_95": float(v.box.map)}
    text = json.dumps(report, indent=2)
    print(text)
    if a.out:
        Path(a.out).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
