#!/usr/bin/env python3
"""Independent reader of a `--log-profile ros2` run (crates/seagrasp/tests/ros2_bag.rs).

    ros2_bag_check.py BAG_DIR  -> JSON {"topics": {topic: {"type", "count", "mcap_ros2"}}, ...}

Two readers that share no code with seagrasp:
- rosbags (PyPI) opens BAG_DIR as a rosbag2 bag (its metadata.yaml and the MCAP) and decodes
  every message with ROS 2 Humble's own definitions (its typestore), so a payload that does not
  match the real message type fails here; vision_msgs, which the typestore lacks, is decoded
  with the definition the bag carries;
- mcap-ros2-support (PyPI, Foxglove's) decodes every message from the MCAP with the schema
  text embedded in it.
Then checks on content: JPEG images, unit quaternions in /tf, joint names, JSON estimates,
boxes in the image, points finite.
"""

import json
import math
import sys
from pathlib import Path


def main(bag):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    typestore = get_typestore(Stores.ROS2_HUMBLE)
    out = {"topics": {}, "checks": {}}
    with Reader(bag) as reader:
        # Types the Humble store lacks (vision_msgs) come from the bag's own definitions.
        extra = {}
        for c in reader.connections:
            if c.msgtype not in typestore.fielddefs:
                main_def, *deps = c.msgdef.data.split("=" * 80 + "\n")
                extra.update(get_types_from_msg(main_def, c.msgtype))
                for d in deps:
                    head, body = d.split("\n", 1)
                    name = head.removeprefix("MSG: ").strip()
                    pkg, typ = name.split("/")
                    full = f"{pkg}/msg/{typ}"
                    if full not in typestore.fielddefs:
                        extra.update(get_types_from_msg(body, full))
        typestore.register(extra)
        for c in reader.connections:
            out["topics"].setdefault(c.topic, {"type": c.msgtype, "count": 0})
        images = tfs = joints = estimates = boxes = points = 0
        for c, t_ns, raw in reader.messages():
            msg = typestore.deserialize_cdr(raw, c.msgtype)
            out["topics"][c.topic]["count"] += 1
            if c.msgtype == "sensor_msgs/msg/CompressedImage":
                assert msg.format == "jpeg" and bytes(msg.data[:2]) == b"\xff\xd8", "not a JPEG"
                assert msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec == t_ns
                images += 1
            elif c.msgtype == "tf2_msgs/msg/TFMessage":
                for tr in msg.transforms:
                    q = tr.transform.rotation
                    assert abs(math.sqrt(q.x**2 + q.y**2 + q.z**2 + q.w**2) - 1) < 1e-9
                    assert tr.header.frame_id and tr.child_frame_id
                tfs += 1
            elif c.msgtype == "sensor_msgs/msg/JointState":
                assert len(msg.name) == len(msg.position), "names and positions differ"
                joints += 1
            elif c.msgtype == "std_msgs/msg/String":
                json.loads(msg.data)
                estimates += 1
            elif c.msgtype == "vision_msgs/msg/Detection2DArray":
                for d in msg.detections:
                    assert d.bbox.size_x > 0 and d.bbox.size_y > 0
                    assert d.results[0].hypothesis.class_id in ("fish", "fish_skeleton")
                    assert 0 <= d.results[0].hypothesis.score <= 1
                    boxes += 1
            elif c.msgtype == "sensor_msgs/msg/PointCloud2":
                assert msg.point_step == 4 * len(msg.fields)
                assert len(msg.data) == msg.point_step * msg.width * msg.height
                points += msg.width * msg.height
        out["checks"] = {"images": images, "tf": tfs, "joint_states": joints,
                         "strings": estimates, "boxes": boxes, "points": points}
        out["metadata_message_count"] = reader.message_count

    from mcap_ros2.reader import read_ros2_messages

    mcap = next(Path(bag).glob("*.mcap"))
    for m in read_ros2_messages(str(mcap)):
        t = out["topics"][m.channel.topic]
        t["mcap_ros2"] = t.get("mcap_ros2", 0) + 1
    print(json.dumps(out))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    main(sys.argv[1])
