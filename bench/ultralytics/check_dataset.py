#!/usr/bin/env python3
"""Independent check of `seagrasp sim dataset` output with Ultralytics' own loaders.

Usage: python3 bench/ultralytics/check_dataset.py DIR [--train-epoch]
(needs `pip install ultralytics`; nothing is downloaded at run time).

1. `check_det_dataset(DIR/data.yaml)`: Ultralytics' data-set check (paths, splits, names).
2. `build_yolo_dataset` for train and val: every image and label file is read and verified by
   Ultralytics' `verify_image_label` (image format and size, 5 columns, normalised coordinates,
   class ids < nc, duplicates); the cache's counts of corrupt files must be 0 and the numbers
   of images and boxes must equal what the label files hold.
3. With --train-epoch: one epoch of YOLOv8n from scratch (no weights: `yolov8n.yaml`) at
   imgsz 320 on the CPU, then Ultralytics' validation, to show the set trains end to end.
Exits non-zero on any failure.
"""
import os
import sys
from pathlib import Path

os.environ.setdefault("YOLO_OFFLINE", "1")

from ultralytics.cfg import get_cfg  # noqa: E402
from ultralytics.data.build import build_yolo_dataset  # noqa: E402
from ultralytics.data.utils import check_det_dataset  # noqa: E402


def train_one_epoch(root: Path) -> None:
    import tempfile
    import time

    from ultralytics import YOLO

    start = time.time()
    with tempfile.TemporaryDirectory() as runs:
        result = YOLO("yolov8n.yaml").train(
            data=str(root / "data.yaml"), epochs=1, imgsz=320, batch=16, workers=0,
            device="cpu", plots=False, amp=False, pretrained=False, project=runs,
            name="smoke", verbose=False)
    print(f"trained one epoch in {time.time() - start:.0f} s:", result.results_dict)


def main(root: Path, train: bool) -> int:
    data = check_det_dataset(str(root / "data.yaml"))
    print("check_det_dataset:", {k: data[k] for k in ("train", "val", "nc", "names")})
    assert data["nc"] == 2 and data["names"] == {0: "fish", 1: "fish_skeleton"}, data["names"]
    cfg = get_cfg(overrides={"imgsz": 640, "task": "detect", "cache": False})
    for split in ("train", "val"):
        ds = build_yolo_dataset(cfg, data[split], batch=4, data=data, mode="val", stride=32)
        files = sorted((root / "labels" / split).glob("*.txt"))
        boxes = sum(len(f.read_text().splitlines()) for f in files)
        got_boxes = sum(len(lb["cls"]) for lb in ds.labels)
        print(f"{split}: {len(ds.labels)} images, {got_boxes} boxes loaded "
              f"({len(files)} label files, {boxes} lines)")
        assert len(ds.labels) == len(files), "images dropped by Ultralytics"
        assert got_boxes == boxes, "boxes dropped by Ultralytics"
        # One batch through the loader's transforms (letterbox, collate).
        item = ds[0]
        assert item["img"].shape[0] == 3, item["img"].shape
    print("ultralytics accepts", root)
    if train:
        train_one_epoch(root)
    return 0


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--train-epoch"]
    if len(args) != 1:
        print(__doc__)
        sys.exit(2)
    sys.exit(main(Path(args[0]).resolve(), "--train-epoch" in sys.argv[1:]))
