"""Reads an affcore MCAP recording with the robotics tools' own Python
readers (no engine code) and checks that every kind of channel is there and
decodes into typed messages.

A ROS 2 recording (profile ``ros2``, CDR) is read twice: by the official
reader ``mcap`` with ``mcap-ros2-support``'s decoder, and by ``rosbags``
(``AnyReader``, which builds its types from the recording's schemas); both
must give every message, the same values, every NICO command and joint
state, and no joint outside NICO's limits. Every channel must carry the
QoS profile rosbag2 offers on playback (``offered_qos_profiles``, read with
PyYAML), every stamp must be its message's log time, after the recording's
epoch, and ``/clock`` must tick. A JSON recording is read by ``mcap`` alone,
its messages parsed as JSON.

usage: python3 read_recording.py RECORDING.mcap [LIMITS.json] [--cut]

--cut: the recording was recovered from a killed run, so the sessions of
its last chunks may have commands whose joint states were never written.
"""

import base64
import json
import math
import sys
from collections import Counter, defaultdict
from pathlib import Path

from mcap.reader import make_reader

REQUIRED = {
    "perception": "affcore_msgs/msg/Perception",
    "memory": "affcore_msgs/msg/Memory",
    "core": "affcore_msgs/msg/Core",
    "mood": "affcore_msgs/msg/Mood",
    "offer": "affcore_msgs/msg/Offer",
    "response": "affcore_msgs/msg/Response",
    "nico/motion/setAngle": "affcore_msgs/msg/SetAngle",
    "nico/faceExpression/sendFaceExpression": "affcore_msgs/msg/FaceExpression",
    "nico/text_to_speech/say": "affcore_msgs/msg/SayTextRequest",
    "joint_states": "sensor_msgs/msg/JointState",
    "nico/face/image": "foxglove_msgs/msg/RawImage",
    "clock": "rosgraph_msgs/msg/Clock",
}
# The log: ROS 2's /rosout in ROS 2's encoding, Foxglove's /log in JSON.
LOGS = {"ros2": ("rosout", "rcl_interfaces/msg/Log"), "json": ("log", "foxglove_msgs/msg/Log")}
# What the JSON encoding names Foxglove's types.
JSON_NAMES = {
    "foxglove_msgs/msg/RawImage": "foxglove.RawImage",
    "foxglove_msgs/msg/Log": "foxglove.Log",
}


def kind_of(topic):
    if topic in ("/log", "/rosout", "/clock"):
        return topic[1:]
    parts = topic.split("/", 3)
    assert parts[1] == "session", topic
    return parts[3]


def field(msg, name):
    return msg[name] if isinstance(msg, dict) else getattr(msg, name)


def read_limits(path):
    motors = json.loads(Path(path).read_text())["motors"]
    return {j: tuple(math.radians(a) for a in m["angle_limit"]) for j, m in motors.items()}


def check_joint_states(topic, msg, limits, t_ns):
    names = list(field(msg, "name"))
    position = list(field(msg, "position"))
    velocity = list(field(msg, "velocity"))
    assert len(names) == len(position) == len(velocity), topic
    assert set(names) == set(limits), (topic, sorted(set(names) ^ set(limits)))
    for name, p in zip(names, position):
        lo, hi = limits[name]
        assert lo - 1e-12 <= p <= hi + 1e-12, f"{topic}: {name} at {p} rad outside [{lo}, {hi}]"
    stamp = field(field(msg, "header"), "stamp")
    assert field(stamp, "sec") * 1_000_000_000 + field(stamp, "nanosec") == t_ns, topic


def nanoseconds(stamp):
    return field(stamp, "sec") * 1_000_000_000 + field(stamp, "nanosec")


def check_stamps(topic, msg, t_ns, epoch_ns):
    """A message's own stamp (a header's, an image's, a log line's or the
    clock's) is its log time, and every time is after the epoch."""
    assert t_ns >= epoch_ns, (topic, t_ns, epoch_ns)
    # `clock` is the time only on /clock (Core's `clock` counts chunks).
    names = ("clock",) if topic == "/clock" else ("header", "timestamp", "stamp")
    for name in names:
        try:
            value = field(msg, name)
        except (KeyError, AttributeError):
            continue
        if name == "header":
            assert field(value, "frame_id"), (topic, "an empty frame_id")
            value = field(value, "stamp")
        if isinstance(value, dict) and "nsec" in value:
            value = {"sec": value["sec"], "nanosec": value["nsec"]}
        assert nanoseconds(value) == t_ns, (topic, name, value, t_ns)


def check_qos(path):
    """Every channel offers a QoS profile as rosbag2 records it."""
    import yaml

    with open(path, "rb") as f:
        channels = make_reader(f).get_summary().channels.values()
    for channel in channels:
        profiles = yaml.safe_load(channel.metadata["offered_qos_profiles"])
        assert isinstance(profiles, list) and len(profiles) == 1, channel.topic
        qos = profiles[0]
        keys = {
            "history", "depth", "reliability", "durability", "deadline", "lifespan",
            "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions",
        }
        assert set(qos) == keys, (channel.topic, sorted(qos))
        assert qos["history"] == 1 and qos["depth"] >= 1, channel.topic
        durability = 1 if channel.topic == "/rosout" else 2
        reliability = 2 if channel.topic == "/clock" else 1
        assert (qos["reliability"], qos["durability"]) == (reliability, durability), channel.topic


def read_mcap(path, decoder_factories):
    """Every message as (topic, schema name, log time, decoded message)."""
    out = []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=decoder_factories)
        header = reader.get_header()
        last = 0
        if decoder_factories:
            stream = reader.iter_decoded_messages(log_time_order=True)
        else:
            stream = ((s, c, m, m) for s, c, m in reader.iter_messages(log_time_order=True))
        for schema, channel, message, decoded in stream:
            assert message.publish_time == message.log_time
            assert message.log_time >= last
            last = message.log_time
            out.append((channel.topic, schema.name, message.log_time, decoded))
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = [a.name for a in reader.iter_attachments()]
        schema_encodings = {s.encoding for s in reader.get_summary().schemas.values()}
        channel_encodings = {c.message_encoding for c in reader.get_summary().channels.values()}
    assert {"run", "session"} <= set(metadata), metadata
    assert attachments and attachments[0].endswith(".toml"), attachments
    return header.profile, schema_encodings, channel_encodings, metadata["run"], out


def check_kinds(messages, names, limits, cut, required, epoch_ns):
    kinds = Counter()
    moved = set()
    stated = set()
    clock = []
    for topic, schema, t_ns, msg in messages:
        kind = kind_of(topic)
        assert names.get(required[kind], required[kind]) == schema, (topic, schema)
        kinds[kind] += 1
        check_stamps(topic, msg, t_ns, epoch_ns)
        if kind == "clock":
            clock.append(t_ns)
        if kind == "joint_states":
            check_joint_states(topic, msg, limits, t_ns)
            stated.add(topic.split("/")[2])
        elif kind == "nico/motion/setAngle":
            lo, hi = limits[field(msg, "param1")]
            assert lo - 1e-12 <= math.radians(field(msg, "param2")) <= hi + 1e-12, (topic, msg)
            assert 0 <= field(msg, "param3") <= 1, (topic, msg)
            moved.add(topic.split("/")[2])
        elif kind == "nico/face/image":
            assert field(msg, "encoding") == "mono8"
            data = field(msg, "data")
            size = len(base64.b64decode(data)) if isinstance(data, str) else len(data)
            assert field(msg, "step") * field(msg, "height") == size, topic
        elif kind == "log":
            assert 0 <= field(msg, "level") <= 5
        elif kind == "rosout":
            assert field(msg, "level") in (10, 20, 30, 40, 50)
            assert field(msg, "name") == "affcore"
    missing = [k for k in required if kinds[k] == 0]
    assert clock == sorted(set(clock)), "the clock ticks forward"
    assert not missing, f"no messages on {missing}"
    assert cut or moved <= stated, f"sessions moved without joint states: {sorted(moved - stated)}"
    return kinds


def epoch_of(run):
    from datetime import datetime

    return int(datetime.fromisoformat(run["epoch"].replace("Z", "+00:00")).timestamp()) * 10**9


def main(path, limits_path, cut):
    limits = read_limits(limits_path)
    with open(path, "rb") as f:
        profile = make_reader(f).get_header().profile
    encoding = "ros2" if profile == "ros2" else "json"
    required = dict(REQUIRED, **dict([LOGS[encoding]]))
    if profile == "ros2":
        from mcap_ros2.decoder import DecoderFactory
        from rosbags.highlevel import AnyReader

        profile, schema_enc, channel_enc, run, messages = read_mcap(path, [DecoderFactory()])
        assert schema_enc == {"ros2msg"} and channel_enc == {"cdr"}, (schema_enc, channel_enc)
        assert run["encoding"] == "ros2"
        kinds = check_kinds(messages, {}, limits, cut, required, epoch_of(run))
        check_qos(path)
        # rosbags: its own MCAP reader and CDR deserialiser, the types built
        # from the recording's schemas.
        by_topic = defaultdict(list)
        for topic, _, t_ns, msg in messages:
            by_topic[topic].append((t_ns, msg))
        read = 0
        with AnyReader([Path(path)]) as reader:
            for connection, t_ns, raw in reader.messages():
                msg = reader.deserialize(raw, connection.msgtype)
                assert connection.msgtype == required[kind_of(connection.topic)], connection
                t_mcap, other = by_topic[connection.topic][0]
                by_topic[connection.topic].pop(0)
                assert t_mcap == t_ns, (connection.topic, t_mcap, t_ns)
                if connection.msgtype == "sensor_msgs/msg/JointState":
                    check_joint_states(connection.topic, msg, limits, t_ns)
                    assert list(msg.position) == list(other.position), connection.topic
                    assert list(msg.name) == list(other.name), connection.topic
                elif connection.msgtype == "affcore_msgs/msg/SetAngle":
                    assert (msg.param1, msg.param2, msg.param3) == (
                        other.param1,
                        other.param2,
                        other.param3,
                    )
                elif connection.msgtype == "affcore_msgs/msg/Offer":
                    assert (msg.round, msg.human_share) == (other.round, other.human_share)
                read += 1
        assert read == len(messages), (read, len(messages))
        assert not any(by_topic.values()), "messages the second reader did not give"
        readers = "mcap + mcap-ros2-support and rosbags"
    else:
        assert profile == "", profile
        profile, schema_enc, channel_enc, run, raw = read_mcap(path, [])
        assert schema_enc == {"jsonschema"} and channel_enc == {"json"}, (schema_enc, channel_enc)
        assert run["encoding"] == "json"
        messages = [(t, s, n, json.loads(m.data)) for (t, s, n, m) in raw]
        kinds = check_kinds(messages, JSON_NAMES, limits, cut, required, epoch_of(run))
        readers = "mcap (JSON)"
    topics = Counter(topic for topic, _, _, _ in messages)
    print(
        f"{path}: profile {profile!r}, {len(messages)} messages on {len(topics)} channels, "
        f"read by {readers}"
    )
    for kind in sorted(kinds):
        print(f"  {kind} [{required[kind]}]: {kinds[kind]}")


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--cut"]
    here = Path(__file__).resolve().parent.parent
    limits = args[1] if len(args) > 1 else here / "config/nico-joint-limits.json"
    main(args[0], limits, "--cut" in sys.argv[1:])
