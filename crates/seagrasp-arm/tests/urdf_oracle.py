#!/usr/bin/env python3
"""Independent oracle of seagrasp's URDF kinematics (crates/seagrasp-arm/tests/urdf_oracle.rs).

    urdf_oracle.py locate                 -> JSON {relative path: absolute path} of the
                                             example-robot-data URDFs (PyPI `example-robot-data`)
    urdf_oracle.py eval IN.json OUT.json  -> forward kinematics by yourdfpy and geometric
                                             Jacobians by KDL (Debian's python3-pykdl)

IN.json: {"urdf": path, "root": link, "tip": link, "gripper_joint": name or null,
          "joints": [chain joint names, in q order], "q": [[...], ...], "gripper": [...]}
OUT.json: {"fk": [4x4 row-major of tip in root, per q], "jacobian": [6 x n row-major, per q]}

yourdfpy parses the URDF itself (lxml) and composes the transforms of its scene graph, mimic
joints included; the KDL chain is built here from yourdfpy's joints the way ROS's kdl_parser
builds it (segment = joint at the joint origin, axis rotated into the parent frame), and KDL's
ChainJntToJacSolver gives the Jacobian of the tip's origin in the root frame. A mimic joint's
KDL column is added, times its multiplier, to the column of the joint it mimics.
"""

import json
import sys
from pathlib import Path

import numpy as np


def locate():
    out = {}
    for p in map(Path, sys.path):
        base = p / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if base.is_dir():
            for f in base.rglob("*.urdf"):
                out.setdefault(str(f.relative_to(base)), str(f))
    print(json.dumps(out))


def kdl_frame(kdl, m):
    r = kdl.Rotation(*[float(m[i, j]) for i in range(3) for j in range(3)])
    return kdl.Frame(r, kdl.Vector(*[float(v) for v in m[:3, 3]]))


def evaluate(inp, outp):
    import PyKDL as kdl
    import yourdfpy

    job = json.loads(Path(inp).read_text())
    robot = yourdfpy.URDF.load(job["urdf"], load_meshes=False, build_scene_graph=True,
                               load_collision_meshes=False, build_collision_scene_graph=False)
    # The chain root -> tip through yourdfpy's joints.
    parent_of = {j.child: j for j in robot.robot.joints}
    chain = []
    link = job["tip"]
    while link != job["root"]:
        j = parent_of[link]
        chain.append(j)
        link = j.parent
    chain.reverse()
    q_names = job["joints"]
    gripper = job.get("gripper_joint")

    kchain = kdl.Chain()
    columns = []  # per KDL joint: (q index or None for the gripper, multiplier, offset, source)
    for j in chain:
        origin = j.origin if j.origin is not None else np.eye(4)
        f = kdl_frame(kdl, origin)
        axis = np.asarray(j.axis if j.axis is not None else [1.0, 0.0, 0.0], float)
        axis = axis / np.linalg.norm(axis)
        a = f.M * kdl.Vector(*axis)
        if j.type in ("revolute", "continuous"):
            kj = kdl.Joint(j.name, f.p, a, kdl.Joint.RotAxis)
        elif j.type == "prismatic":
            kj = kdl.Joint(j.name, f.p, a, kdl.Joint.TransAxis)
        else:
            kj = kdl.Joint(j.name)
        kchain.addSegment(kdl.Segment(j.child, kj, f))
        if j.type == "fixed":
            continue
        if j.mimic is not None:
            src, mult, off = j.mimic.joint, j.mimic.multiplier or 1.0, j.mimic.offset or 0.0
        else:
            src, mult, off = j.name, 1.0, 0.0
        idx = q_names.index(src) if src in q_names else None
        if idx is None and src != gripper:
            raise SystemExit(f"joint {j.name} follows {src}, neither a chain joint nor the gripper")
        columns.append((idx, mult, off))

    fk_solver = kdl.ChainFkSolverPos_recursive(kchain)
    jac_solver = kdl.ChainJntToJacSolver(kchain)
    n = len(q_names)
    fks, jacs = [], []
    for q, g in zip(job["q"], job["gripper"]):
        cfg = {name: float(v) for name, v in zip(q_names, q)}
        if gripper is not None:
            cfg[gripper] = float(g)
        robot.update_cfg(cfg)
        t = robot.get_transform(frame_to=job["tip"], frame_from=job["root"])
        fks.append(np.asarray(t, float).reshape(-1).tolist())

        qk = kdl.JntArray(kchain.getNrOfJoints())
        for c, (idx, mult, off) in enumerate(columns):
            qk[c] = off + mult * (q[idx] if idx is not None else g)
        jk = kdl.Jacobian(kchain.getNrOfJoints())
        jac_solver.JntToJac(qk, jk)
        frame = kdl.Frame()
        fk_solver.JntToCart(qk, frame)
        # KDL's own FK must agree with yourdfpy's (two independent compositions).
        kp = np.array([frame.p[i] for i in range(3)])
        if np.abs(kp - np.asarray(t)[:3, 3]).max() > 1e-9:
            raise SystemExit(f"KDL and yourdfpy disagree on the tip position: {kp} vs {np.asarray(t)[:3, 3]}")
        jac = np.zeros((6, n))
        for c, (idx, mult, _) in enumerate(columns):
            if idx is not None:
                jac[:, idx] += mult * np.array([jk[r, c] for r in range(6)])
        jacs.append(jac.reshape(-1).tolist())
    Path(outp).write_text(json.dumps({"fk": fks, "jacobian": jacs}))


if __name__ == "__main__":
    if sys.argv[1:2] == ["locate"]:
        locate()
    elif sys.argv[1:2] == ["eval"] and len(sys.argv) == 4:
        evaluate(sys.argv[2], sys.argv[3])
    else:
        raise SystemExit(__doc__)
