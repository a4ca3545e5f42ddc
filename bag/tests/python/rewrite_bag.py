"""Re-write an MCAP recording with Foxglove's `mcap_ros2` writer, message by message.

    python3 rewrite_bag.py IN.mcap OUT.mcap [--swap-odom-stamps TOPIC]

Every message of IN is decoded with `mcap_ros2`'s decoder (from the schema text IN carries) and
encoded again by `mcap_ros2.writer.Writer` (zstd chunks of 1 MiB, its own schema, channel and
index records), keeping each message's log and publish time. So the copy holds the same messages
as IN, laid out by another library: a reader that depends on how guider's writer lays out a
file gives another answer on it.

`--swap-odom-stamps TOPIC`: in the copy, the header stamps of the second and third messages on
TOPIC are exchanged while their log times stay as they were, so that header stamps run backwards
in log order once: what a driver with a clock fault records, and what guider's own writer
(which logs each message at its stamp) cannot produce.

Prints the number of messages written.
"""

import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer


def main():
    args = sys.argv[1:]
    swap_topic = None
    if "--swap-odom-stamps" in args:
        i = args.index("--swap-odom-stamps")
        swap_topic = args[i + 1]
        del args[i : i + 2]
    src, dst = args
    with open(src, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        messages = [
            (schema, channel, message, decoded)
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=True
            )
        ]
    if swap_topic is not None:
        on_topic = [m for m in messages if m[1].topic == swap_topic]
        if len(on_topic) < 3:
            sys.exit(f"{src}: fewer than three messages on {swap_topic}")
        a, b = on_topic[1][3].header, on_topic[2][3].header
        a.stamp, b.stamp = b.stamp, a.stamp
    with open(dst, "wb") as f:
        w = Writer(f)
        schemas = {}
        for schema, channel, message, decoded in messages:
            if schema.id not in schemas:
                schemas[schema.id] = w.register_msgdef(schema.name, schema.data.decode())
            w.write_message(
                channel.topic,
                schemas[schema.id],
                decoded,
                log_time=message.log_time,
                publish_time=message.publish_time,
                sequence=message.sequence,
            )
        w.finish()
    print(len(messages))


if __name__ == "__main__":
    main()
