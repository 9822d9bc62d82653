#!/usr/bin/env python3
"""Decode an MCAP file with the Python `mcap` and `mcap-ros2-support` packages.

Prints one JSON object per line: the summary statistics, every channel, every metadata record,
every attachment, and every message decoded with `mcap_ros2.decoder.DecoderFactory` from the
schema text in the file alone (no ROS installation). Floats are printed as the hex of their
little-endian IEEE 754 double (`{"$f64": "..."}`) and byte blobs as hex (`{"$bytes": "..."}`),
so the Rust test compares them exactly.

Usage: decode_mcap.py FILE.mcap
Exit status 2 when the packages are missing (the Rust test reports it).
"""

import json
import struct
import sys

try:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
except ImportError as e:  # pragma: no cover - reported by the Rust test
    print(
        f"missing Python package ({e}); install with: pip install mcap mcap-ros2-support",
        file=sys.stderr,
    )
    sys.exit(2)


def conv(v):
    if isinstance(v, bool):
        return v
    if isinstance(v, (bytes, bytearray, memoryview)):
        return {"$bytes": bytes(v).hex()}
    if isinstance(v, float):
        return {"$f64": struct.pack("<d", v).hex()}
    if isinstance(v, int):
        return v
    if isinstance(v, str):
        return v
    if isinstance(v, (list, tuple)):
        return [conv(x) for x in v]
    if hasattr(v, "__slots__"):
        return {k: conv(getattr(v, k)) for k in v.__slots__}
    if hasattr(v, "tolist"):  # array.array / numpy
        return [conv(x) for x in v.tolist()]
    raise TypeError(f"cannot convert {type(v)!r}")


def main(path):
    out = sys.stdout
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        stats = summary.statistics if summary is not None else None
        out.write(
            json.dumps(
                {
                    "kind": "summary",
                    "profile": reader.get_header().profile,
                    "message_count": stats.message_count if stats else None,
                    "chunk_count": stats.chunk_count if stats else None,
                    "channel_count": stats.channel_count if stats else None,
                }
            )
            + "\n"
        )
        if summary is not None:
            for cid in sorted(summary.channels):
                ch = summary.channels[cid]
                schema = summary.schemas.get(ch.schema_id)
                out.write(
                    json.dumps(
                        {
                            "kind": "channel",
                            "topic": ch.topic,
                            "message_encoding": ch.message_encoding,
                            "schema": schema.name if schema else "",
                            "schema_encoding": schema.encoding if schema else "",
                            "metadata": dict(ch.metadata),
                        }
                    )
                    + "\n"
                )
        for md in reader.iter_metadata():
            out.write(
                json.dumps({"kind": "metadata", "name": md.name, "entries": dict(md.metadata)})
                + "\n"
            )
        for att in reader.iter_attachments():
            out.write(
                json.dumps(
                    {
                        "kind": "attachment",
                        "name": att.name,
                        "media_type": att.media_type,
                        "log_time": att.log_time,
                        "create_time": att.create_time,
                        "data": {"$bytes": bytes(att.data).hex()},
                    }
                )
                + "\n"
            )
        for schema, channel, message, decoded in reader.iter_decoded_messages(
            log_time_order=True
        ):
            out.write(
                json.dumps(
                    {
                        "kind": "message",
                        "topic": channel.topic,
                        "schema": schema.name,
                        "log_time": message.log_time,
                        "publish_time": message.publish_time,
                        "sequence": message.sequence,
                        "fields": conv(decoded),
                    }
                )
                + "\n"
            )


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(64)
    main(sys.argv[1])
