#!/usr/bin/env python3
"""seagrasp's tracker against the `trackers` package (Roboflow) on the same detections.

For each seed: `seagrasp experiment tracking --seed S --out DIR/seed-S` (skipped when its
report exists), then
  (a) every tracker file seagrasp wrote (DIR/seed-S/trackers/<name>/<seq>.txt) scored by
      `trackers.eval.evaluate_mot_sequences` and compared, sequence by sequence and combined,
      with the numbers seagrasp computed itself (report.json);
  (b) `trackers`' ByteTrack, OC-SORT and SORT run on each sequence's det/det.txt (boxes and
      scores only, no frames), exactly as `trackers track --detections det.txt` runs them,
      their MOT output written beside seagrasp's and scored by the same evaluator.
Prints the per-seed and all-seeds tables (all sequences of all seeds combined, TrackEval's
COMBINED) and writes DIR/summary.json.

Usage:
  python3 bench/trackers/run.py --seeds 0-9 --out /tmp/mot [--scenes 3] [--seagrasp PATH]
  python3 bench/trackers/run.py --check-only DIR   # (a) only, on an existing output folder
"""

from __future__ import annotations

import argparse
import configparser
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import supervision as sv
from trackers import ByteTrackTracker, OCSORTTracker, SORTTracker
from trackers.eval import evaluate_mot_sequences
from trackers.io.mot import _mot_frame_to_detections, _MOTOutput, load_mot_file

METRICS = ["CLEAR", "HOTA", "Identity"]
# What is compared with seagrasp's own numbers: (report.json path, trackers' attribute).
COMPARED = [
    ("hota.hota", ("HOTA", "HOTA")),
    ("hota.det_a", ("HOTA", "DetA")),
    ("hota.ass_a", ("HOTA", "AssA")),
    ("hota.loc_a", ("HOTA", "LocA")),
    ("identity.idf1", ("Identity", "IDF1")),
    ("clear.mota", ("CLEAR", "MOTA")),
    ("clear.id_switches", ("CLEAR", "IDSW")),
]
PEERS = {
    "bytetrack": ByteTrackTracker,
    "ocsort": OCSORTTracker,
    "sort": SORTTracker,
}


def frame_rate(seq_dir: Path) -> float:
    ini = configparser.ConfigParser()
    ini.read(seq_dir / "seqinfo.ini")
    return float(ini["Sequence"]["frameRate"])


def seq_length(seq_dir: Path) -> int:
    ini = configparser.ConfigParser()
    ini.read(seq_dir / "seqinfo.ini")
    return int(ini["Sequence"]["seqLength"])


def sequences(root: Path) -> list[str]:
    lines = (root / "seqmaps" / "seagrasp.txt").read_text().split()
    return [s for s in lines if s != "name"]


def run_peer(name: str, root: Path, seq: str, params: dict) -> None:
    """`trackers track --detections det.txt --tracker NAME` for one sequence, in-process."""
    seq_dir = root / seq
    out = root / "trackers" / name / f"{seq}.txt"
    out.parent.mkdir(parents=True, exist_ok=True)
    det_path = seq_dir / "det" / "det.txt"
    dets = load_mot_file(det_path) if det_path.stat().st_size > 0 else {}
    tracker = PEERS[name](frame_rate=frame_rate(seq_dir), **params)
    with _MOTOutput(out) as mot:
        for k in range(1, seq_length(seq_dir) + 1):
            d = _mot_frame_to_detections(dets[k]) if k in dets else sv.Detections.empty()
            mot.write(k, tracker.update(d))
    if out.stat().st_size == 0:
        # The evaluator refuses an empty file; a row with id -1 is ignored by it.
        out.write_text("1,-1,0,0,1,1,0,-1,-1,-1\n")


def evaluate(root: Path, tracker: str):
    # The evaluator refuses an empty MOT file (a sequence where a tracker reported nothing, e.g.
    # seagrasp's when Search found no object); a row with id -1 is ignored by it.
    for f in (root / "trackers" / tracker).glob("*.txt"):
        if f.stat().st_size == 0:
            f.write_text("1,-1,0,0,1,1,0,-1,-1,-1\n")
    # Likewise an empty ground truth (a scene whose objects never came into view): a row with
    # the consider flag 0 is dropped by it.
    for f in root.glob("*/gt/gt.txt"):
        if f.stat().st_size == 0:
            f.write_text("1,-1,0,0,1,1,0,1,-1\n")
    return evaluate_mot_sequences(
        gt_dir=root,
        tracker_dir=root / "trackers" / tracker,
        seqmap=root / "seqmaps" / "seagrasp.txt",
        metrics=METRICS,
    )


def get(d: dict, path: str) -> float:
    for k in path.split("."):
        d = d[k]
    return float(d)


def scores(res) -> dict:
    """HOTA, DetA, AssA, IDF1, MOTA, IDsw of a trackers SequenceResult."""
    return {
        "HOTA": res.HOTA.HOTA,
        "DetA": res.HOTA.DetA,
        "AssA": res.HOTA.AssA,
        "IDF1": res.Identity.IDF1,
        "MOTA": res.CLEAR.MOTA,
        "IDsw": res.CLEAR.IDSW,
    }


def check(root: Path) -> float:
    """(a): seagrasp's numbers against trackers' evaluator on the same files; the largest
    absolute difference."""
    report = json.loads((root / "report.json").read_text())
    worst = 0.0
    for i, name in enumerate(t for t, _ in report["combined"]):
        res = evaluate(root, name)
        pairs = [(s["name"], s["metrics"][i][1]) for s in report["sequences"]]
        pairs.append(("COMBINED", report["combined"][i][1]))
        for seq, ours in pairs:
            theirs = res.aggregate if seq == "COMBINED" else res.sequences[seq]
            for path, (family, attr) in COMPARED:
                a = get(ours, path)
                b = float(getattr(getattr(theirs, family), attr))
                worst = max(worst, abs(a - b))
                if abs(a - b) > 1e-3:
                    print(f"  DIFFER {root.name} {name} {seq} {path}: seagrasp {a} trackers {b}")
    return worst


def table(title: str, rows: dict) -> None:
    print(title)
    print(f"  {'tracker':<28} {'HOTA':>6} {'DetA':>6} {'AssA':>6} {'IDF1':>6} {'MOTA':>6} {'IDsw':>5}")
    for name, s in rows.items():
        print(
            f"  {name:<28} {100 * s['HOTA']:6.1f} {100 * s['DetA']:6.1f} {100 * s['AssA']:6.1f}"
            f" {100 * s['IDF1']:6.1f} {100 * s['MOTA']:6.1f} {int(s['IDsw']):5d}"
        )


def parse_seeds(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            out.extend(range(int(a), int(b) + 1))
        else:
            out.append(int(part))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--scenes", type=int, default=3)
    ap.add_argument("--out", type=Path, default=Path("/tmp/seagrasp-mot"))
    ap.add_argument("--seagrasp", default="target/release/seagrasp")
    ap.add_argument("--check-only", type=Path, help="only compare the metrics in this folder")
    args = ap.parse_args()

    if args.check_only:
        worst = check(args.check_only)
        print(f"largest |seagrasp − trackers.eval| over all metrics: {worst:.2e}")
        return 0 if worst <= 1e-3 else 1

    seeds = parse_seeds(args.seeds)
    names: list[str] = []
    per_seed = {}
    worst = 0.0
    # For the all-seeds COMBINED row: every sequence's trackers result, per tracker.
    all_results: dict[str, list] = {}
    for seed in seeds:
        root = args.out / f"seed-{seed}"
        if not (root / "report.json").exists():
            subprocess.run(
                [args.seagrasp, "experiment", "tracking", "--seed", str(seed), "--scenes",
                 str(args.scenes), "--out", str(root), "--json"],
                check=True, stdout=subprocess.DEVNULL,
            )
        report = json.loads((root / "report.json").read_text())
        ours = [t for t, _ in report["combined"]]
        for seq in sequences(root):
            for peer in PEERS:
                run_peer(peer, root, seq, {})
        worst = max(worst, check(root))
        names = ours + list(PEERS)
        rows = {}
        for name in names:
            res = evaluate(root, name)
            rows[name] = scores(res.aggregate)
            all_results.setdefault(name, []).extend(res.sequences.values())
        per_seed[seed] = rows
        table(f"seed {seed} ({len(report['sequences'])} sequences, combined)", rows)

    # All sequences of all seeds together, as TrackEval combines sequences.
    from trackers.eval.evaluate import _aggregate_metrics

    overall = {
        name: scores(_aggregate_metrics({f"{i}": r for i, r in enumerate(results)}, METRICS))
        for name, results in all_results.items()
    }
    table(f"all {len(seeds)} seeds ({sum(len(v) for v in all_results.values()) // len(all_results)} sequences, combined)", overall)
    # Per-seed wins.
    best_peer = {s: max(per_seed[s][p]["IDF1"] for p in PEERS) for s in seeds}
    best_peer_hota = {s: max(per_seed[s][p]["HOTA"] for p in PEERS) for s in seeds}
    idf1_wins = sum(per_seed[s]["seagrasp"]["IDF1"] >= best_peer[s] for s in seeds)
    hota_wins = sum(per_seed[s]["seagrasp"]["HOTA"] >= best_peer_hota[s] for s in seeds)
    print(f"seagrasp ≥ the best `trackers` tracker: IDF1 on {idf1_wins}/{len(seeds)} seeds, HOTA on {hota_wins}/{len(seeds)} seeds")
    print(f"largest |seagrasp − trackers.eval| over all metrics, sequences and trackers: {worst:.2e}")
    summary = {
        "seeds": seeds,
        "per_seed": {str(k): v for k, v in per_seed.items()},
        "overall": overall,
        "idf1_wins": idf1_wins,
        "hota_wins": hota_wins,
        "max_metric_difference": worst,
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
