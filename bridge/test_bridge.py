"""The bridge against the rosbridge stand-in: every command of a real run's
sink arrives, valid against NICO's definitions, in time order, speech never
overlapping, no joint commanded faster than the rate; bad input and a
silent robot are errors that say what is wrong.

AFFCORE_BIN names the engine's binary (default target/debug/affcore)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

import nico_bridge  # noqa: E402
import rosbridge_standin  # noqa: E402

LIMITS = REPO / "config/nico-joint-limits.json"


@pytest.fixture(scope="module")
def sink(tmp_path_factory):
    """The command sink of the small study, as the engine writes it."""
    binary = os.environ.get("AFFCORE_BIN", str(REPO / "target/debug/affcore"))
    out = tmp_path_factory.mktemp("study")
    subprocess.run(
        [binary, "run", str(REPO / "tests/data/study-small.toml"), "--out", str(out)],
        check=True,
        capture_output=True,
    )
    return out / "nico-commands.jsonl"


def standin(**kw):
    motors = json.loads(LIMITS.read_text())["motors"]
    s = rosbridge_standin.StandIn({j: tuple(m["angle_limit"]) for j, m in motors.items()}, **kw)
    return s, rosbridge_standin.serve(s)


def test_every_command_arrives_valid_in_order_and_within_the_rates(sink):
    s, server = standin(seconds_per_char=0.0004)
    try:
        code = nico_bridge.main(
            [str(sink), "--url", f"ws://127.0.0.1:{server.port}", "--pace", "50",
             "--joint-rate", "20", "--session", "p00-"]
        )
    finally:
        server.shutdown()
    assert code == 0
    assert s.errors == []
    lines = [json.loads(t) for t in sink.read_text().splitlines()]
    want = sorted(
        ((l["t_ns"], i), l) for i, l in enumerate(lines) if l["session"].startswith("p00-")
    )
    got = s.received
    assert len(got) == len(want) > 10
    # In time order, each as the engine wrote it.
    for (_, line), arrived in zip(want, got):
        assert arrived["topic"] == line["topic"] and arrived["msg"] == line["msg"]
    times = [r["t"] for r in got]
    assert times == sorted(times)
    # Speech waits for the previous utterance's duration.
    speech = [r for r in got if r["topic"] == "/nico/text_to_speech/say"]
    assert len(speech) > 2
    for a, b in zip(speech, speech[1:]):
        assert b["t"] - a["t"] >= a["duration"] - 1e-3, (a, b)
    # No joint gets more than 20 commands a second. A publish is fire and
    # forget, so an arrival is its send time plus a transit time that varies
    # on a loaded machine (one CI run saw two commands 47.6 ms apart that
    # were sent at least 50 ms apart): each gap may lose up to half the
    # interval to transit, and over a joint's commands the rate holds within
    # one transit. The sender's spacing itself is exact
    # (test_the_rates_hold_at_the_sender).
    joints = {}
    for r in got:
        if r["topic"] == "/nico/motion/setAngle":
            joints.setdefault(r["msg"]["param1"], []).append(r["t"])
    assert {"head_y", "head_z"} <= set(joints)
    for joint, ts in joints.items():
        for a, b in zip(ts, ts[1:]):
            assert b - a >= 0.5 / 20, (joint, a, b)
        assert ts[-1] - ts[0] >= (len(ts) - 1) / 20 - 0.025, (joint, ts)


class FakeClock:
    """A clock that moves only when the bridge sleeps or a call takes time."""

    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now

    def sleep(self, seconds):
        assert seconds > 0
        self.now += seconds


class FakeRobot:
    def __init__(self, clock, call_seconds=0.01, duration=0.3):
        self.clock, self.call_seconds, self.duration = clock, call_seconds, duration
        self.sent = []

    def publish(self, topic, ros_type, msg):
        self.sent.append((self.clock(), topic, msg))

    def call(self, service, ros_type, args):
        self.sent.append((self.clock(), service, args))
        self.clock.now += self.call_seconds
        return {"duration": self.duration}


def test_the_rates_hold_at_the_sender(sink):
    lines = [json.loads(t) for t in sink.read_text().splitlines()]
    lines = [l for l in lines if l["session"].startswith("p00-")]
    queue = nico_bridge.Queue()
    for i, line in enumerate(lines):
        queue.put(i, line)
    queue.finish()
    clock = FakeClock()
    robot = FakeRobot(clock)
    assert nico_bridge.run(queue, robot, 50.0, 20.0, clock=clock, sleep=clock.sleep) == len(lines)
    assert len(robot.sent) == len(lines)
    start, t0 = robot.sent[0][0], min(l["t_ns"] for l in lines)
    joints, speech = {}, []
    for (t, topic, msg), line in zip(robot.sent, sorted(lines, key=lambda l: l["t_ns"])):
        assert topic == line["topic"]
        # Never before its time stamp at pace 50.
        assert t >= start + (line["t_ns"] - t0) / 1e9 / 50 - 1e-9
        if topic == "/nico/motion/setAngle":
            joint = msg["param1"]
            if joint in joints:
                assert t - joints[joint] >= 1 / 20 - 1e-9, (joint, t)
            joints[joint] = t
        elif topic == "/nico/text_to_speech/say":
            speech.append(t)
    assert {"head_y", "head_z"} <= set(joints)
    assert len(speech) > 2
    for a, b in zip(speech, speech[1:]):
        assert b - a >= robot.call_seconds + robot.duration - 1e-9


def test_the_pace_spaces_commands_by_their_time_stamps(sink):
    # Two commands 2 simulated seconds apart at pace 10 arrive >= 0.2 s apart.
    lines = [json.loads(t) for t in sink.read_text().splitlines()]
    first = next(l for l in lines if l["topic"] == "/nico/faceExpression/sendFaceExpression")
    later = dict(first, t_ns=first["t_ns"] + 2_000_000_000)
    path = sink.parent / "two.jsonl"
    path.write_text(json.dumps(first) + "\n" + json.dumps(later) + "\n")
    s, server = standin()
    try:
        code = nico_bridge.main(
            [str(path), "--url", f"ws://127.0.0.1:{server.port}", "--pace", "10", "--all-sessions"]
        )
        assert code == 0
    finally:
        server.shutdown()
    assert len(s.received) == 2
    assert s.received[1]["t"] - s.received[0]["t"] >= 0.2 - 1e-3


def test_the_stand_in_catches_what_nico_would_refuse():
    s = rosbridge_standin.StandIn({"head_y": (-89.0, 79.0)})
    s.handle(json.dumps({"op": "advertise", "topic": "/nico/motion/setAngle", "type": "nicomsg/sff"}))
    for msg in [
        {"param1": "head_y", "param2": "12", "param3": 0.1},
        {"param1": "head_y", "param2": 95.0, "param3": 0.1},
        {"param1": "tail", "param2": 0.0, "param3": 0.1},
        {"param1": "head_y", "param2": 0.0},
        {"param1": "head_y", "param2": 0.0, "param3": 0.1, "param4": 1},
    ]:
        s.handle(json.dumps({"op": "publish", "topic": "/nico/motion/setAngle", "msg": msg}))
    s.handle(json.dumps({"op": "advertise", "topic": "/nico/motion/setAngle", "type": "nicomsg/s"}))
    s.handle(json.dumps({"op": "call_service", "service": "/nico/text_to_speech/say", "args": {"text": 1}}))
    assert len(s.errors) == 7, s.errors
    assert s.received == []


def say(**changes):
    """A speech command of the sink's kind with `changes` to its request."""
    msg = {"text": "I offer you 3 points.", "language": "en-GB", "pitch": 0.0, "speed": 1.0, "blocking": True}
    msg.update(changes)
    return {"t_ns": 0, "session": "p00-x", "topic": "/nico/text_to_speech/say", "type": "nicomsg/SayText", "msg": msg}


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda l: dict(l, topic="/nico/motion/setAngles"), "field `topic`"),
        (lambda l: dict(l, type="nicomsg/s"), "field `type`"),
        (lambda l: dict(l, msg=dict(l["msg"], param2=200.0)), "field `msg.param2` = 200.0"),
        (lambda l: dict(l, msg=dict(l["msg"], param1="tail")), "field `msg.param1` = 'tail'"),
        (lambda l: dict(l, msg={"param1": "head_y"}), "field `param2` is missing"),
        (lambda l: {k: v for k, v in l.items() if k != "t_ns"}, "field `t_ns` is missing"),
        (lambda l: dict(l, session=5), "field `session` = 5"),
        (lambda l: dict(l, t_ns=l["t_ns"] + 25 * 3600 * 10**9), "due 25 hours after the first command at --pace 1.0"),
        (
            lambda l: dict(l, topic="/nico/faceExpression/sendFaceExpression", type="nicomsg/s", msg={"param1": "smile"}),
            "field `msg.param1` = 'smile': not one of NICO's face presets",
        ),
        (lambda l: say(text="x" * 1001), "field `msg.text`: 1001 characters"),
        (lambda l: say(text="  "), "field `msg.text`: 2 characters"),
        (lambda l: say(speed=0.0), "field `msg.speed` = 0.0"),
        (lambda l: say(pitch=3.0), "field `msg.pitch` = 3.0"),
        (lambda l: say(language=""), "field `msg.language` is empty"),
    ],
)
def test_a_bad_line_stops_the_bridge_before_anything_is_sent(sink, tmp_path, change, message, capsys):
    lines = [json.loads(t) for t in sink.read_text().splitlines()]
    motion = next(l for l in lines if l["topic"] == "/nico/motion/setAngle")
    path = tmp_path / "bad.jsonl"
    path.write_text(json.dumps(lines[0]) + "\n" + json.dumps(change(motion)) + "\n")
    s, server = standin()
    try:
        # At pace 1, so that a far-future time stamp would be waited for.
        code = nico_bridge.main(
            [str(path), "--url", f"ws://127.0.0.1:{server.port}", "--pace", "1", "--all-sessions"]
        )
    finally:
        server.shutdown()
    assert code == 2
    err = capsys.readouterr().err
    assert f"{path}:2: " in err and message in err, err
    assert s.received == []


def test_a_robot_that_does_not_answer_is_named(sink, tmp_path, capsys):
    lines = [json.loads(t) for t in sink.read_text().splitlines()]
    say = next(l for l in lines if l["topic"] == "/nico/text_to_speech/say")
    path = tmp_path / "say.jsonl"
    path.write_text(json.dumps(say) + "\n")
    s, server = standin(answer=False)
    try:
        code = nico_bridge.main(
            [str(path), "--url", f"ws://127.0.0.1:{server.port}", "--pace", "0", "--speech-timeout", "0.5",
             "--all-sessions"]
        )
    finally:
        server.shutdown()
    assert code == 2
    assert "/nico/text_to_speech/say: no answer within 0.5 s" in capsys.readouterr().err


def test_no_robot_is_a_clear_error(sink, capsys):
    code = nico_bridge.main([str(sink), "--url", "ws://127.0.0.1:1", "--speech-timeout", "2", "--all-sessions"])
    assert code == 2
    assert "cannot connect to rosbridge" in capsys.readouterr().err


def test_commands_stream_from_a_running_engine(tmp_path):
    """`sink = "-"`: the engine's standard output piped into the bridge."""
    binary = os.environ.get("AFFCORE_BIN", str(REPO / "target/debug/affcore"))
    scenario = tmp_path / "streamed.toml"
    scenario.write_text(
        (REPO / "tests/data/study-small.toml")
        .read_text()
        .replace('sink = "nico-commands.jsonl"', 'sink = "-"')
    )
    s, server = standin(seconds_per_char=0.0001)
    try:
        engine = subprocess.Popen(
            [binary, "run", str(scenario), "--out", str(tmp_path / "out")],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
        )
        bridge = subprocess.run(
            [sys.executable, str(HERE / "nico_bridge.py"), "-", "--url", f"ws://127.0.0.1:{server.port}",
             "--pace", "0", "--joint-rate", "1000", "--session", "p01-"],
            stdin=engine.stdout,
            capture_output=True,
            text=True,
            timeout=300,
        )
        engine.stdout.close()
        assert engine.wait() == 0
    finally:
        server.shutdown()
    assert bridge.returncode == 0, bridge.stderr
    assert s.errors == []
    assert len(s.received) > 10
    assert {r["topic"] for r in s.received} == set(nico_bridge.INTERFACES)


def test_the_sessions_must_be_named(sink, capsys):
    """Without --session or --all-sessions, sessions run side by side would
    be interleaved on one robot: refused with argparse's usage error."""
    with pytest.raises(SystemExit) as ended:
        nico_bridge.main([str(sink), "--url", "ws://127.0.0.1:1"])
    assert ended.value.code == 2
    assert "one of the arguments --session --all-sessions is required" in capsys.readouterr().err


@pytest.mark.parametrize(
    "bad, message",
    [
        (b'{"t_ns": 1, "session": 5, "topic": "/nico/motion/setAngle", "type": "nicomsg/sff", "msg": {}}\n',
         "standard input:2: field `session` = 5"),
        (b"\xff\xfe not text\n", "standard input:2: not UTF-8"),
        (b"[1, 2]\n", "standard input:2: not a JSON object"),
    ],
)
def test_any_line_from_standard_input_stops_the_bridge_cleanly(sink, bad, message):
    """A line that is not a command, after a good one, ends the bridge with
    exit 2 naming the line, instead of leaving it waiting for ever."""
    first = sink.read_bytes().splitlines(keepends=True)[0]
    s, server = standin(seconds_per_char=0.0001)
    try:
        bridge = subprocess.run(
            [sys.executable, str(HERE / "nico_bridge.py"), "-", "--url", f"ws://127.0.0.1:{server.port}",
             "--pace", "0", "--all-sessions"],
            input=first + bad,
            capture_output=True,
            timeout=60,
        )
    finally:
        server.shutdown()
    err = bridge.stderr.decode()
    assert bridge.returncode == 2, err
    assert message in err, err
    assert s.errors == []
