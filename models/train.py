#!/usr/bin/env python3
"""Training recipe of seagrasp's shipped detector, `models/seagrasp-det.onnx`.

Renders the training set with seagrasp itself (`seagrasp sim dataset`), trains the YOLOv8 layout
of `models/seagrasp-det.yaml` from scratch with Ultralytics on the CPU (no pretrained weights:
nothing is downloaded), exports it to ONNX with Ultralytics' exporter (which stores the class
names, stride and input size in the file's metadata) and writes `models/seagrasp-det.json` with
the recipe, the versions and the time it took.

    python3 -m venv /tmp/ulvenv && /tmp/ulvenv/bin/pip install ultralytics onnx
    cargo build --release
    # stage 1: from scratch
    /tmp/ulvenv/bin/python models/train.py --seagrasp target/release/seagrasp --work /tmp/st1 \
        --images 2000 --seed 1 --epochs 30
    # stage 2: stage 1's best checkpoint on a fresh set, for a fixed wall time
    /tmp/ulvenv/bin/python models/train.py --seagrasp target/release/seagrasp --work /tmp/st2 \
        --images 4000 --seed 2 --init /tmp/st1/run/weights/best.pt --hours 1.85 --close-mosaic 5

Evaluation on a held-out set is `models/evaluate.py`.
"""

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("YOLO_OFFLINE", "1")  # never reach a model hub or a font server

HERE = Path(__file__).resolve().parent


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seagrasp", required=True, help="the seagrasp binary (cargo build --release)")
    ap.add_argument("--work", required=True, help="folder for the data set and Ultralytics' run")
    ap.add_argument("--images", type=int, default=3000, help="rendered images (train + val)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the rendered training set")
    ap.add_argument("--turbidity-max", type=float, default=0.9)
    ap.add_argument("--close-fraction", type=float, default=0.0,
                    help="fraction of views stepped close to the object (seagrasp sim dataset --close-fraction)")
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--imgsz", type=int, default=320, help="network input side, pixels")
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--init", help="start from this checkpoint (a previous stage's best.pt) instead of from scratch")
    ap.add_argument("--hours", type=float,
                    help="train for this wall time instead of --epochs (Ultralytics fits the schedule to it)")
    ap.add_argument("--close-mosaic", type=int, default=10, help="last epochs trained without mosaic")
    ap.add_argument("--out", default=str(HERE / "seagrasp-det.onnx"))
    a = ap.parse_args()

    work = Path(a.work).resolve()
    work.mkdir(parents=True, exist_ok=True)
    data = work / "data"
    t0 = time.time()
    subprocess.run(
        [a.seagrasp, "sim", "dataset", "--out", str(data), "--images", str(a.images), "--seed", str(a.seed),
         "--turbidity-max", str(a.turbidity_max), "--val-fraction", "0.1",
         "--close-fraction", str(a.close_fraction)],
        check=True,
    )
    t_data = time.time() - t0

    import torch
    import ultralytics
    from ultralytics import YOLO

    torch.manual_seed(0)
    # Stage 1 builds the layout from scratch; a later stage (--init) continues from a checkpoint of
    # an earlier one, with a fresh learning-rate schedule, on a freshly rendered set.
    model = YOLO(a.init if a.init else str(HERE / "seagrasp-det.yaml"), task="detect")
    t1 = time.time()
    model.train(
        data=str(data / "data.yaml"), epochs=a.epochs, imgsz=a.imgsz, batch=a.batch, device="cpu",
        workers=2, cache="ram", pretrained=bool(a.init), seed=0, deterministic=True, plots=False,
        close_mosaic=a.close_mosaic, **({"time": a.hours} if a.hours else {}),
        project=str(work), name="run", exist_ok=True, amp=False, verbose=False,
        # The camera never sees the pool upside down; colour is the fish/skeleton cue, so the hue
        # jitter stays small.
        flipud=0.0, fliplr=0.5, hsv_h=0.005,
    )
    t_train = time.time() - t1
    best = work / "run" / "weights" / "best.pt"
    exported = YOLO(str(best)).export(format="onnx", imgsz=a.imgsz, opset=12, simplify=False, dynamic=False)
    shutil.copyfile(exported, a.out)
    metrics = YOLO(str(best)).val(data=str(data / "data.yaml"), imgsz=a.imgsz, device="cpu", plots=False,
                                  project=str(work), name="val", exist_ok=True)
    recipe = {
        "model": Path(a.out).name,
        "layout": "models/seagrasp-det.yaml (YOLOv8, width 0.125, depth 0.33)",
        "data": {"command": f"seagrasp sim dataset --images {a.images} --seed {a.seed} "
                            f"--turbidity-max {a.turbidity_max} --val-fraction 0.1 --close-fraction {a.close_fraction}",
                 "seconds": round(t_data, 1)},
        "train": {"init": a.init, "hours": a.hours, "epochs": a.epochs, "imgsz": a.imgsz, "batch": a.batch, "seconds": round(t_train, 1),
                  "device": "cpu", "threads": torch.get_num_threads(), "machine": platform.machine()},
        "val_of_training_set": {"map50": float(metrics.box.map50), "map50_95": float(metrics.box.map)},
        "versions": {"ultralytics": ultralytics.__version__, "torch": torch.__version__,
                     "python": platform.python_version()},
        "bytes": os.path.getsize(a.out),
    }
    Path(a.out).with_suffix(".json").write_text(json.dumps(recipe, indent=2) + "\n")
    print(json.dumps(recipe, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
