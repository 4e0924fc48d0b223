"""Reads an affcore MCAP recording with the official Python reader (no
engine code) and checks that every kind of channel is there and decodes.

usage: python3 read_recording.py RECORDING.mcap
"""

import json
import sys
from collections import Counter

from mcap.reader import make_reader

REQUIRED = {
    "perception": "affcore.Perception",
    "memory": "affcore.Memory",
    "core": "affcore.Core",
    "mood": "affcore.Mood",
    "offer": "affcore.Offer",
    "response": "affcore.Response",
    "nico/motion/setAngle": "nicomsg/sff",
    "nico/faceExpression/sendFaceExpression": "nicomsg/s",
    "nico/text_to_speech/say": "nicomsg/SayText",
    "nico/face/image": "foxglove.RawImage",
}


def main(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {s.name for s in summary.schemas.values()}
        topics = Counter()
        schema_of = {}
        kinds = Counter()
        last = 0
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            assert schema.encoding == "jsonschema", schema.encoding
            assert channel.message_encoding == "json", channel.message_encoding
            body = json.loads(message.data)
            assert message.publish_time == message.log_time
            assert message.log_time >= last
            last = message.log_time
            topics[channel.topic] += 1
            schema_of[channel.topic] = schema.name
            if channel.topic == "/log":
                kinds["log"] += 1
                assert schema.name == "foxglove.Log" and 0 <= body["level"] <= 5
                continue
            parts = channel.topic.split("/", 3)
            assert parts[1] == "session", channel.topic
            kind = parts[3]
            assert REQUIRED[kind] == schema.name, (channel.topic, schema.name)
            kinds[kind] += 1
            if kind == "nico/face/image":
                assert body["encoding"] == "mono8"
                assert body["step"] * body["height"] == len(__import__("base64").b64decode(body["data"]))
        metadata = {m.name for m in reader.iter_metadata()}
        attachments = [a.name for a in reader.iter_attachments()]
    missing = [k for k in list(REQUIRED) + ["log"] if kinds[k] == 0]
    assert not missing, f"no messages on {missing}"
    assert {"run", "session"} <= metadata, metadata
    assert attachments and attachments[0].endswith(".toml"), attachments
    print(f"{path}: {sum(topics.values())} messages on {len(topics)} channels, "
          f"schemas {sorted(schemas)}, metadata {sorted(metadata)}, attachments {attachments}")
    for kind in sorted(kinds):
        print(f"  {kind}: {kinds[kind]}")
    print("channels:")
    for topic in sorted(topics):
        print(f"  {topic} [{schema_of[topic]}]: {topics[topic]} messages")


if __name__ == "__main__":
    main(sys.argv[1])
