#!/usr/bin/env python3
"""Cut the seed MCAPs of fuzz/corpus/mcap/ from a simulated trial (docs/reliability.md, "Fuzzing").

usage: python3 fuzz/make_mcap_seeds.py TRIAL.mcap OUT_DIR

TRIAL.mcap is `guider simulate --participants 1 --tasks T1 --out DIR`'s DIR/P1_T1.mcap. Needs the
PyPI package `mcap` (with `zstandard` and `lz4`). Each seed keeps the first few messages of some
topics, re-written with their original schemas and CDR bytes: a zstd-chunked file with CRCs (as a
recorder writes it), and three without CRCs (an LZ4-chunked one, an uncompressed chunked one, an
unchunked one), so that the fuzzer's mutations get past the CRC checks into the decoders.
"""
import sys

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer


def cut(src, dst, keep, compression=CompressionType.ZSTD, **options):
    counts = {}
    with open(src, "rb") as f, open(dst, "wb") as out:
        w = Writer(out, compression=compression, chunk_size=64 * 1024, **options)
        w.start(profile="ros2", library="guider-fuzz-seed")
        schemas, channels = {}, {}
        for schema, channel, msg in make_reader(f).iter_messages():
            if counts.get(channel.topic, 0) >= keep.get(channel.topic, 0):
                continue
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if schema.id not in schemas:
                schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = w.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id], channel.metadata
                )
            w.add_message(channels[channel.id], msg.log_time, msg.data, msg.publish_time, msg.sequence)
        w.finish()


def main():
    src, out = sys.argv[1], sys.argv[2]
    nav = {"/map": 1, "/guider/labels": 2, "/odom": 10, "/tf": 10}
    manip = {
        "/guider/labels": 2,
        "/guider/events": 4,
        "/tcp_pose": 10,
        "/camera/color/camera_info": 1,
        "/camera/aligned_depth_to_color/camera_info": 1,
        "/odom": 3,
        "/tf": 3,
    }
    streams = {"/guider/labels": 2, "/odom": 5, "/tf": 5, "/tcp_pose": 5}
    cut(src, f"{out}/nav.mcap", nav)
    cut(src, f"{out}/manip_lz4_nocrc.mcap", manip, CompressionType.LZ4, enable_crcs=False)
    cut(src, f"{out}/manip_plain_nocrc.mcap", manip, CompressionType.NONE, enable_crcs=False)
    cut(src, f"{out}/tf_odom_unchunked_nocrc.mcap", streams, CompressionType.NONE,
        use_chunking=False, enable_crcs=False)


if __name__ == "__main__":
    main()
