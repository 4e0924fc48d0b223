"""Carries affcore's NICO commands to a NICO robot over the rosbridge
protocol.

The engine writes NICO's commands as JSON lines (the ``[nico] sink`` of a
scenario: one ``{"t_ns", "session", "topic", "type", "msg"}`` a line, ``msg``
holding exactly the fields of NICO's ROS message or service request). This
bridge reads them from a file, or from standard input while a run writes
them (``sink = "-"``), and sends them to a rosbridge server on the robot's
ROS master (``roslaunch rosbridge_server rosbridge_websocket.launch``): it
advertises and publishes ``/nico/motion/setAngle`` (``nicomsg/sff``) and
``/nico/faceExpression/sendFaceExpression`` (``nicomsg/s``), and calls the
service ``/nico/text_to_speech/say`` (``nicomsg/SayText``). rosbridge speaks
to ROS 1 and ROS 2 alike, so nothing of ROS is needed where this runs.

What it guarantees:

- **Order**: commands go out in the order of their time stamps (ties in the
  order of the lines), one at a time; a command that must wait delays every
  later one, so the robot never sees them reordered. From standard input a
  command is ordered among those that have arrived.
- **Timing**: a command is due at its time stamp, scaled by ``--pace``
  (simulated seconds a wall second; 1 = real time, 0 = at once), from the
  first command.
- **Speech**: the service returns NICO's ``duration`` of the utterance; the
  next speech waits until that much time has passed since the call
  returned, so utterances never overlap. A call that gets no answer within
  ``--speech-timeout`` seconds stops the bridge with an error naming it.
- **Joints**: every angle is checked against NICO's limits (``--limits``, its
  motor configuration; a command outside them, or for a joint it lacks, is
  refused and the bridge stops before sending it; in a file, before
  sending anything), speeds must lie in
  [0, 1], and no joint gets more than ``--joint-rate`` commands a second
  (later ones wait).
- **Everything NICO would refuse, refused first**: face presets outside
  NICO's eight, speech with an empty or over-long text (at most
  1,000 characters), a speed outside (0, 4], a pitch outside [-2, 2]
  octaves or no language (the engine's own ``[nico]`` ranges), and a time
  stamp that would be due more than 24 hours after the first command at
  ``--pace`` (the bridge would wait for it; at pace 0 nothing waits).
- **One robot, one run's sessions**: ``--session PREFIX`` (the sessions
  whose name starts with it) or ``--all-sessions`` must be given, so that
  sessions run side by side are never interleaved on one robot by default.
- **Any line**: a line that is not a command (not UTF-8, not JSON, a field
  of the wrong type) stops the bridge cleanly, naming ``FILE:LINE`` and the
  field (exit 2; from standard input after the commands before it).

usage: python3 nico_bridge.py [--url ws://HOST:9090] [--limits FILE]
           [--pace P] [--joint-rate R] (--session PREFIX | --all-sessions)
           COMMANDS.jsonl|-
"""

import argparse
import heapq
import itertools
import json
import math
import sys
import threading
import time
from pathlib import Path

#: NICO's interfaces (the nicomsg package): topic or service, ROS type, and
#: the fields of the message or service request.
INTERFACES = {
    "/nico/motion/setAngle": (
        "topic",
        "nicomsg/sff",
        [("param1", "string"), ("param2", "float64"), ("param3", "float64")],
    ),
    "/nico/faceExpression/sendFaceExpression": ("topic", "nicomsg/s", [("param1", "string")]),
    "/nico/text_to_speech/say": (
        "service",
        "nicomsg/SayText",
        [
            ("text", "string"),
            ("language", "string"),
            ("pitch", "float64"),
            ("speed", "float64"),
            ("blocking", "bool"),
        ],
    ),
}


#: NICO's face presets (nicoface).
PRESETS = {"happiness", "sadness", "anger", "disgust", "surprise", "fear", "neutral", "clear"}
#: The longest line NICO is asked to say.
MAX_TEXT = 1000
#: How long after the first command a command may be due, in wall seconds.
MAX_AHEAD_SECONDS = 24 * 3600


class BridgeError(Exception):
    """A command that cannot be carried, or a robot that does not answer."""


def field_errors(fields, msg):
    """What is wrong with ``msg`` against a definition's ``fields``."""
    if not isinstance(msg, dict):
        return [f"not an object: {msg!r}"]
    errors = []
    names = [n for n, _ in fields]
    for extra in sorted(set(msg) - set(names)):
        errors.append(f"field `{extra}` is not in the definition")
    for name, kind in fields:
        if name not in msg:
            errors.append(f"field `{name}` is missing")
            continue
        value = msg[name]
        ok = {
            "string": isinstance(value, str),
            "bool": isinstance(value, bool),
            "float64": isinstance(value, (int, float))
            and not isinstance(value, bool)
            and math.isfinite(value),
        }[kind]
        if not ok:
            errors.append(f"field `{name}` = {value!r}: not a {kind}")
    return errors


def read_limits(path):
    """Joint -> (lower, upper) degrees from a NICO motor configuration."""
    try:
        motors = json.loads(Path(path).read_text())["motors"]
        return {j: (float(m["angle_limit"][0]), float(m["angle_limit"][1])) for j, m in motors.items()}
    except (OSError, ValueError, KeyError, TypeError, IndexError) as e:
        raise BridgeError(f"{path}: not a motor configuration with angle limits ({e})") from e


def parse_line(text, where, limits):
    """One sink line as a command; errors name the line and the field."""
    try:
        line = json.loads(text)
    except ValueError as e:
        raise BridgeError(f"{where}: not JSON ({e})") from e
    if not isinstance(line, dict):
        raise BridgeError(f"{where}: not a JSON object")
    for key in ("t_ns", "session", "topic", "type", "msg"):
        if key not in line:
            raise BridgeError(f"{where}: field `{key}` is missing")
    if not isinstance(line["t_ns"], int) or isinstance(line["t_ns"], bool) or line["t_ns"] < 0:
        raise BridgeError(f"{where}: field `t_ns` = {line['t_ns']!r}: not nanoseconds")
    if not isinstance(line["session"], str):
        raise BridgeError(f"{where}: field `session` = {line['session']!r}: not a session's name")
    topic = line["topic"]
    if topic not in INTERFACES:
        raise BridgeError(f"{where}: field `topic` = {topic!r}: not one of NICO's {sorted(INTERFACES)}")
    _, ros_type, fields = INTERFACES[topic]
    if line["type"] != ros_type:
        raise BridgeError(f"{where}: field `type` = {line['type']!r}: {topic} takes {ros_type}")
    errors = field_errors(fields, line["msg"])
    if errors:
        raise BridgeError(f"{where}: field `msg` ({ros_type}): " + "; ".join(errors))
    msg = line["msg"]
    if ros_type == "nicomsg/sff":
        joint, angle, speed = msg["param1"], msg["param2"], msg["param3"]
        if joint not in limits:
            raise BridgeError(f"{where}: field `msg.param1` = {joint!r}: NICO has no such joint")
        lo, hi = limits[joint]
        if not lo <= angle <= hi:
            raise BridgeError(f"{where}: field `msg.param2` = {angle}: {joint} moves in [{lo}, {hi}] degrees")
        if not 0 <= speed <= 1:
            raise BridgeError(f"{where}: field `msg.param3` = {speed}: a fraction of maximum speed in [0, 1]")
    elif ros_type == "nicomsg/s":
        if msg["param1"] not in PRESETS:
            raise BridgeError(f"{where}: field `msg.param1` = {msg['param1']!r}: not one of NICO's face presets {sorted(PRESETS)}")
    elif ros_type == "nicomsg/SayText":
        text = msg["text"]
        if not text.strip() or len(text) > MAX_TEXT:
            raise BridgeError(f"{where}: field `msg.text`: {len(text)} characters; a line NICO says has 1 to {MAX_TEXT}")
        if not 0 < msg["speed"] <= 4:
            raise BridgeError(f"{where}: field `msg.speed` = {msg['speed']}: must lie in (0, 4]")
        if not -2 <= msg["pitch"] <= 2:
            raise BridgeError(f"{where}: field `msg.pitch` = {msg['pitch']}: must lie in [-2, 2] octaves")
        if not msg["language"].strip():
            raise BridgeError(f"{where}: field `msg.language` is empty")
    return line


class Rosbridge:
    """A rosbridge client: advertise, publish, call a service."""

    def __init__(self, ws, timeout):
        self.ws = ws
        self.timeout = timeout
        self.ids = itertools.count(1)
        self.advertised = set()

    def send(self, op):
        self.ws.send(json.dumps(op))

    def publish(self, topic, ros_type, msg):
        if topic not in self.advertised:
            self.send({"op": "advertise", "topic": topic, "type": ros_type})
            self.advertised.add(topic)
        self.send({"op": "publish", "topic": topic, "msg": msg})

    def call(self, service, ros_type, args):
        """Calls `service` and returns its response's values."""
        call_id = f"call:{service}:{next(self.ids)}"
        self.send({"op": "call_service", "id": call_id, "service": service, "type": ros_type, "args": args})
        deadline = time.monotonic() + self.timeout
        while True:
            left = deadline - time.monotonic()
            try:
                reply = json.loads(self.ws.recv(timeout=max(left, 0)))
            except TimeoutError:
                raise BridgeError(f"{service}: no answer within {self.timeout} s") from None
            if reply.get("op") == "service_response" and reply.get("id") == call_id:
                if not reply.get("result", False):
                    raise BridgeError(f"{service}: the call failed: {reply.get('values')!r}")
                return reply.get("values") or {}

    def unadvertise(self):
        for topic in sorted(self.advertised):
            self.send({"op": "unadvertise", "topic": topic})


class Queue:
    """Commands in time order (ties in line order) as they arrive."""

    def __init__(self):
        self.heap = []
        self.done = False
        self.error = None
        self.cond = threading.Condition()

    def put(self, order, line):
        with self.cond:
            heapq.heappush(self.heap, (line["t_ns"], order, line))
            self.cond.notify()

    def finish(self, error=None):
        with self.cond:
            self.done, self.error = True, error
            self.cond.notify()

    def get(self):
        """The earliest command, or None when all are sent."""
        with self.cond:
            while not self.heap and not self.done:
                self.cond.wait()
            if self.error:
                raise self.error
            return heapq.heappop(self.heap)[2] if self.heap else None


def read_into(queue, stream, name, limits, session, pace=0.0):
    """Puts the commands of `stream` (bytes, a line each) whose session
    starts with `session` into `queue`; the first line that is not one ends
    it with an error naming the line. Nothing escapes: a reader that died
    would leave the sender waiting for ever."""
    number = 0
    first = None
    try:
        for number, raw in enumerate(stream, 1):
            where = f"{name}:{number}"
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError as e:
                raise BridgeError(f"{where}: not UTF-8 ({e})") from e
            if not text.strip():
                continue
            line = parse_line(text, where, limits)
            if first is None:
                first = line["t_ns"]
            elif pace > 0 and (line["t_ns"] - first) / 1e9 / pace > MAX_AHEAD_SECONDS:
                hours = (line["t_ns"] - first) / 1e9 / pace / 3600
                raise BridgeError(
                    f"{where}: field `t_ns` = {line['t_ns']}: due {hours:.0f} hours after the first command "
                    f"at --pace {pace}; at most 24"
                )
            if line["session"].startswith(session):
                queue.put(number, line)
        queue.finish()
    except BridgeError as e:
        queue.finish(e)
    except Exception as e:  # noqa: BLE001 - any fault ends the bridge, named
        queue.finish(BridgeError(f"{name}:{number + 1}: cannot be read ({type(e).__name__}: {e})"))


def run(queue, robot, pace, joint_rate, clock=time.monotonic, sleep=time.sleep):
    """Sends every command of `queue` to `robot`; returns how many."""
    start = t0 = None
    joint_free = {}
    speech_free = 0.0
    sent = 0
    while (line := queue.get()) is not None:
        now = clock()
        if start is None:
            start, t0 = now, line["t_ns"]
        due = start + (line["t_ns"] - t0) / 1e9 / pace if pace > 0 else now
        topic, msg = line["topic"], line["msg"]
        kind, ros_type, _ = INTERFACES[topic]
        if ros_type == "nicomsg/sff":
            due = max(due, joint_free.get(msg["param1"], 0.0))
        elif kind == "service":
            due = max(due, speech_free)
        if due > now:
            sleep(due - now)
        if kind == "service":
            values = robot.call(topic, ros_type, msg)
            duration = values.get("duration", 0.0)
            if not isinstance(duration, (int, float)) or not math.isfinite(duration) or duration < 0:
                raise BridgeError(f"{topic}: duration {duration!r} is not seconds")
            speech_free = clock() + duration
        else:
            robot.publish(topic, ros_type, msg)
            if ros_type == "nicomsg/sff":
                joint_free[msg["param1"]] = clock() + 1.0 / joint_rate
        sent += 1
    return sent


def main(argv=None):
    here = Path(__file__).resolve().parent.parent
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("commands", help="the JSON-lines command sink, or - for standard input")
    p.add_argument("--url", default="ws://localhost:9090", help="the rosbridge server")
    p.add_argument("--limits", default=here / "config/nico-joint-limits.json", help="NICO's motor configuration")
    p.add_argument("--pace", type=float, default=1.0, help="simulated seconds a wall second (0: at once)")
    p.add_argument("--joint-rate", type=float, default=10.0, help="at most this many commands a second per joint")
    p.add_argument("--speech-timeout", type=float, default=30.0, help="seconds to wait for the speech service")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--session", help="only the sessions whose name starts with this (e.g. p00-)")
    which.add_argument("--all-sessions", action="store_true", help="every session, interleaved in time order")
    args = p.parse_args(argv)
    session = "" if args.all_sessions else args.session
    try:
        if not (math.isfinite(args.pace) and args.pace >= 0):
            raise BridgeError(f"--pace {args.pace}: must be at least 0")
        if not (math.isfinite(args.joint_rate) and args.joint_rate > 0):
            raise BridgeError(f"--joint-rate {args.joint_rate}: must be above 0")
        limits = read_limits(args.limits)
        queue = Queue()
        if args.commands == "-":
            reader = threading.Thread(
                target=read_into, args=(queue, sys.stdin.buffer, "standard input", limits, session, args.pace),
                daemon=True,
            )
            reader.start()
        else:
            try:
                with open(args.commands, "rb") as f:
                    read_into(queue, f, args.commands, limits, session, args.pace)
            except OSError as e:
                raise BridgeError(f"{args.commands}: cannot read ({e.strerror})") from e
            if queue.error:
                # A bad line in a file: nothing is sent.
                raise queue.error
        from websockets.sync.client import connect

        try:
            connection = connect(args.url, open_timeout=args.speech_timeout)
        except (OSError, TimeoutError) as e:
            raise BridgeError(f"{args.url}: cannot connect to rosbridge ({e})") from e
        with connection as ws:
            robot = Rosbridge(ws, args.speech_timeout)
            try:
                sent = run(queue, robot, args.pace, args.joint_rate)
            finally:
                robot.unadvertise()
    except BridgeError as e:
        print(f"nico_bridge: {e}", file=sys.stderr)
        return 2
    print(f"nico_bridge: {sent} commands sent to {args.url}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
