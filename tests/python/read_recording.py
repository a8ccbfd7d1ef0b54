"""Read an enclose recording.mcap with the Python `mcap` package.

usage: read_recording.py RECORDING

Prints one JSON line: per topic, the message count, the message encoding and the schema's
name and encoding; the metadata names; and the first state message, decoded.
"""

import json
import sys

from mcap.reader import make_reader


def main() -> int:
    topics = {}
    first_state = None
    with open(sys.argv[1], "rb") as f:
        reader = make_reader(f)
        metadata = [m.name for m in reader.iter_metadata()]
        for schema, channel, message in reader.iter_messages():
            t = topics.setdefault(channel.topic, {
                "count": 0,
                "message_encoding": channel.message_encoding,
                "schema": schema.name if schema else None,
                "schema_encoding": schema.encoding if schema else None,
            })
            t["count"] += 1
            if first_state is None and channel.topic.endswith("/state"):
                first_state = json.loads(message.data)
    print(json.dumps({"topics": topics, "metadata": metadata, "first_state": first_state}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
