"""A stand-in for NICO's rosbridge server: it speaks the rosbridge protocol
(advertise, publish, call_service, unadvertise), checks every message
against NICO's message definitions and joint limits, answers the speech
service with a duration, and keeps what arrived with its wall time.

Its definitions are written here from NICO's nicomsg package on their own
(not imported from the bridge), so that a bridge that sends a wrong field,
type or topic is caught.

usage: python3 rosbridge_standin.py [--port 9090] [--limits FILE] [--log FILE.json]
"""

import argparse
import json
import math
import threading
import time
from pathlib import Path

#: nicomsg/sff.msg, nicomsg/s.msg and the request of nicomsg/SayText.srv.
TOPICS = {
    "/nico/motion/setAngle": ("nicomsg/sff", {"param1": str, "param2": float, "param3": float}),
    "/nico/faceExpression/sendFaceExpression": ("nicomsg/s", {"param1": str}),
}
SERVICES = {
    "/nico/text_to_speech/say": (
        "nicomsg/SayText",
        {"text": str, "language": str, "pitch": float, "speed": float, "blocking": bool},
    ),
}
PRESETS = {"happiness", "sadness", "anger", "disgust", "surprise", "fear", "neutral", "clear"}


def type_errors(fields, msg):
    if not isinstance(msg, dict):
        return [f"{msg!r} is not a message"]
    errors = [f"unknown field {k!r}" for k in msg if k not in fields]
    for name, kind in fields.items():
        value = msg.get(name)
        if kind is float:
            good = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        else:
            good = isinstance(value, kind)
        if not good:
            errors.append(f"{name} = {value!r} is not a {kind.__name__}")
    return errors


class StandIn:
    """What arrived, and what was wrong with it."""

    def __init__(self, limits, seconds_per_char=0.002, answer=True):
        self.limits = limits
        self.seconds_per_char = seconds_per_char
        self.answer = answer
        self.received = []
        self.errors = []
        self.advertised = {}
        self.lock = threading.Lock()

    def speech_duration(self, args):
        return self.seconds_per_char * len(args["text"]) / args["speed"]

    def handle(self, text):
        """One rosbridge operation; returns the reply to send, if any."""
        t = time.monotonic()
        try:
            op = json.loads(text)
        except ValueError:
            return self.error(f"not JSON: {text[:80]!r}")
        kind = op.get("op")
        if kind == "advertise":
            topic, ros_type = op.get("topic"), op.get("type")
            if topic not in TOPICS or TOPICS[topic][0] != ros_type:
                return self.error(f"advertise {topic!r} as {ros_type!r}: not one of NICO's topics")
            self.advertised[topic] = ros_type
        elif kind == "unadvertise":
            self.advertised.pop(op.get("topic"), None)
        elif kind == "publish":
            topic, msg = op.get("topic"), op.get("msg")
            if topic not in self.advertised:
                return self.error(f"publish on {topic!r} before advertising it")
            errors = type_errors(TOPICS[topic][1], msg)
            if not errors and topic == "/nico/motion/setAngle":
                joint = msg["param1"]
                if joint not in self.limits:
                    errors.append(f"no joint {joint!r}")
                else:
                    lo, hi = self.limits[joint]
                    if not lo <= msg["param2"] <= hi:
                        errors.append(f"{joint} at {msg['param2']} outside [{lo}, {hi}]")
                if not 0 <= msg["param3"] <= 1:
                    errors.append(f"speed {msg['param3']} outside [0, 1]")
            if not errors and topic == "/nico/faceExpression/sendFaceExpression":
                if msg["param1"] not in PRESETS:
                    errors.append(f"no face preset {msg['param1']!r}")
            if errors:
                return self.error(f"{topic}: " + "; ".join(errors))
            self.record(t, topic, msg, None)
        elif kind == "call_service":
            service, args = op.get("service"), op.get("args")
            if service not in SERVICES:
                return self.error(f"no service {service!r}")
            errors = type_errors(SERVICES[service][1], args)
            if not errors and not args["speed"] > 0:
                errors.append(f"speed {args['speed']} is not above 0")
            if errors:
                return self.error(f"{service}: " + "; ".join(errors))
            duration = self.speech_duration(args)
            self.record(t, service, args, duration)
            if not self.answer:
                return None
            return {
                "op": "service_response",
                "id": op.get("id"),
                "service": service,
                "values": {"duration": duration},
                "result": True,
            }
        else:
            return self.error(f"unknown op {kind!r}")
        return None

    def record(self, t, topic, msg, duration):
        with self.lock:
            self.received.append({"t": t, "topic": topic, "msg": msg, "duration": duration})

    def error(self, message):
        with self.lock:
            self.errors.append(message)
        return {"op": "status", "level": "error", "msg": message}


def serve(standin, host="127.0.0.1", port=0):
    """Starts serving in a thread; returns the server (``.port``, ``.shutdown()``)."""
    from websockets.sync.server import serve as ws_serve

    def connection(ws):
        for text in ws:
            reply = standin.handle(text)
            if reply is not None:
                ws.send(json.dumps(reply))

    server = ws_serve(connection, host, port)
    server.port = server.socket.getsockname()[1]
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


def main():
    here = Path(__file__).resolve().parent.parent
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--port", type=int, default=9090)
    p.add_argument("--limits", default=here / "config/nico-joint-limits.json")
    p.add_argument("--log", help="write what arrived and the errors here on Ctrl-C")
    args = p.parse_args()
    motors = json.loads(Path(args.limits).read_text())["motors"]
    standin = StandIn({j: tuple(m["angle_limit"]) for j, m in motors.items()})
    server = serve(standin, port=args.port)
    print(f"rosbridge stand-in on ws://127.0.0.1:{server.port}", flush=True)
    try:
        while True:
            time.sleep(1)
    except KeyboardInterrupt:
        server.shutdown()
    if args.log:
        Path(args.log).write_text(json.dumps({"received": standin.received, "errors": standin.errors}, indent=1))
    print(f"{len(standin.received)} commands, {len(standin.errors)} errors")


if __name__ == "__main__":
    main()
