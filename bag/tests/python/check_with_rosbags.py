#!/usr/bin/env python3
"""Independent check of guider-bag schemas and CDR against ROS 2 Jazzy's own definitions, as
shipped inside the `rosbags` package (which does not use the schema text stored in the file).

For every channel of FILE.mcap: (1) the stored ros2msg schema, parsed by rosbags, must generate
the same normalised definition as Jazzy's built-in type; (2) the first message must decode with
the built-in Jazzy type to the same values as `mcap-ros2-support` decodes with the stored schema.

Prints JSON {topic: {"type", "schema_matches", "values_match", "detail"}}. Exit 2 if a package is
missing: pip install mcap mcap-ros2-support rosbags
"""
import dataclasses
import json
import re
import sys

try:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
except ImportError as exc:  # pragma: no cover
    print(f"missing Python package ({exc}); run: pip install mcap mcap-ros2-support rosbags", file=sys.stderr)
    sys.exit(2)

SEP = re.compile(r"^={80}$", re.MULTILINE)


def plain(value):
    """Decoded value of either library -> comparable JSON-ready value."""
    if isinstance(value, (bytes, bytearray, memoryview)):
        return list(bytes(value))
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if dataclasses.is_dataclass(value):
        # Leave out rosbags' type tag and constants (ROS constants are upper case, fields lower).
        return {
            f.name: plain(getattr(value, f.name))
            for f in dataclasses.fields(value)
            if f.name != "__msgtype__" and not f.name.isupper()
        }
    if hasattr(value, "__slots__") and not isinstance(value, (str, int, float, bool)):
        return {k: plain(getattr(value, k)) for k in value.__slots__}
    return value


def own_types(name, text):
    """rosbags type definitions parsed from a stored ros2msg schema."""
    types = {}
    sections = SEP.split(text)
    for i, section in enumerate(sections):
        section = section.strip("\n")
        if i == 0:
            types.update(get_types_from_msg(section, name))
            continue
        first, _, body = section.partition("\n")
        dep = first.removeprefix("MSG: ").strip()
        pkg, typ = dep.split("/")
        types.update(get_types_from_msg(body, f"{pkg}/msg/{typ}"))
    return types


def main(path):
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            if channel.topic in out:
                continue
            name = schema.name
            mine = get_typestore(Stores.EMPTY)
            mine.register(own_types(name, schema.data.decode()))
            expected = jazzy.generate_msgdef(name, ros_version=2)[0]
            got = mine.generate_msgdef(name, ros_version=2)[0]
            ref = plain(jazzy.deserialize_cdr(message.data, name))
            ours = plain(decoded)
            out[channel.topic] = {
                "type": name,
                "schema_matches": expected == got,
                "values_match": ref == ours,
                "detail": None if expected == got and ref == ours else {"jazzy": expected, "ours": got, "jazzy_values": ref, "our_values": ours},
            }
    json.dump(out, sys.stdout, sort_keys=True)
    print()


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print("usage: check_with_rosbags.py FILE.mcap", file=sys.stderr)
        sys.exit(1)
    main(sys.argv[1])
