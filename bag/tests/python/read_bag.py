#!/usr/bin/env python3
"""Reference cross-check for guider-bag: read an MCAP file with the Python `mcap` and
`mcap-ros2-support` packages (the ros2msg schema text in the file is all they use) and print JSON.

Output: {"profile": ..., "library": ..., "topics": {topic: {"type", "encoding", "schema_encoding",
"count", "log_times_ns" (first 5), "first" (the first message, fully decoded), "probe" (one
field per type)}}}. Byte arrays become lists of ints; floats are printed exactly (repr).

Exit 2 with a message if the packages are missing: pip install mcap mcap-ros2-support
"""
import json
import sys

try:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
except ImportError as exc:  # pragma: no cover - depends on the machine
    print(f"missing Python package ({exc}); run: pip install mcap mcap-ros2-support", file=sys.stderr)
    sys.exit(2)


def plain(value):
    """Decoded ROS message -> JSON-ready value (same keys as the Rust structs' serde output)."""
    if isinstance(value, (bytes, bytearray, memoryview)):
        return list(bytes(value))
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if hasattr(value, "__slots__") and not isinstance(value, (str, int, float, bool)):
        return {name: plain(getattr(value, name)) for name in value.__slots__}
    if hasattr(value, "tolist"):  # array.array / numpy
        return value.tolist()
    return value


def probe(type_name, msg):
    """One characteristic field per type, as the brief asks."""
    if type_name == "nav_msgs/msg/Odometry":
        return {"pose_x": msg.pose.pose.position.x, "child_frame_id": msg.child_frame_id}
    if type_name == "sensor_msgs/msg/Image":
        return {"width": msg.width, "encoding": msg.encoding}
    if type_name == "nav_msgs/msg/OccupancyGrid":
        return {"resolution": msg.info.resolution}
    if type_name == "tf2_msgs/msg/TFMessage":
        return {"child_frame_id": msg.transforms[0].child_frame_id if msg.transforms else None}
    if type_name == "sensor_msgs/msg/CameraInfo":
        return {"fx": msg.k[0]}
    if type_name == "std_msgs/msg/String":
        return {"data": msg.data}
    if type_name == "geometry_msgs/msg/PoseStamped":
        return {"frame_id": msg.header.frame_id}
    if type_name == "sensor_msgs/msg/PointCloud2":
        return {"point_step": msg.point_step}
    return None


def main(path):
    out = {"topics": {}}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        out["profile"] = header.profile
        out["library"] = header.library
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            entry = out["topics"].setdefault(
                channel.topic,
                {
                    "type": schema.name,
                    "encoding": channel.message_encoding,
                    "schema_encoding": schema.encoding,
                    "count": 0,
                    "log_times_ns": [],
                    "first": plain(decoded),
                    "probe": probe(schema.name, decoded),
                },
            )
            entry["count"] += 1
            if len(entry["log_times_ns"]) < 5:
                entry["log_times_ns"].append(message.log_time)
    json.dump(out, sys.stdout, sort_keys=True)
    print()


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print("usage: read_bag.py FILE.mcap", file=sys.stderr)
        sys.exit(1)
    main(sys.argv[1])
