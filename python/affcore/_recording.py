"""Reading a run's recording (an MCAP file, either encoding) back as one
table per topic."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from . import _native
from ._types import StrPath


def _flatten(body: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """A message's nested fields as one level, named by their path
    (``header.stamp.sec``, ``affect.valence``); lists stay as they are."""
    flat: dict[str, Any] = {}
    for name, value in body.items():
        key = f"{prefix}{name}"
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{key}."))
        else:
            flat[key] = value
    return flat


class Recording:
    """A recording's messages, one table per topic.

    Attributes
    ----------
    path : pathlib.Path
    topics : dict
        Each topic's messages by topic: a pandas DataFrame with a row per
        message, indexed by its time (``time``, UTC), with ``log_time``
        (nanoseconds since 1970) and one column per field, nested fields
        named by their path (``header.stamp.sec``, ``affect.valence``);
        without pandas, a list of dicts of the same columns.
    types : dict
        Each topic's message type (``affcore_msgs/msg/Mood``, ...).
    metadata : dict
        Every metadata record's fields, by record name, one dict per
        record: ``metadata["run"][0]`` (seed, scenario, version, engine,
        encoding, epoch), ``metadata["session"]`` one per session.
    """

    def __init__(self, path: StrPath, topics: Iterable[str] | None = None) -> None:
        self.path = Path(path)
        if isinstance(topics, str):
            raise TypeError("topics: a list of topic names, not one string")
        wanted = None if topics is None else [str(t) for t in topics]
        read = json.loads(_native.read_recording(str(self.path), wanted))
        self.metadata: dict[str, list[dict[str, str]]] = read["metadata"]
        rows: dict[str, list[dict[str, Any]]] = {}
        self.types: dict[str, str] = {}
        for message in read["messages"]:
            topic = message["topic"]
            self.types.setdefault(topic, message["schema"])
            row = {"log_time": message["log_time"]}
            row.update(_flatten(message["body"]))
            rows.setdefault(topic, []).append(row)
        self.topics: dict[str, Any] = {topic: _table(r) for topic, r in rows.items()}

    def __getitem__(self, topic: str) -> Any:
        if topic not in self.topics:
            raise KeyError(f"{topic!r}: the recording has topics {sorted(self.topics)}")
        return self.topics[topic]

    def __contains__(self, topic: object) -> bool:
        return topic in self.topics

    def __len__(self) -> int:
        return len(self.topics)

    def session(self, name: str) -> dict[str, Any]:
        """The tables of session `name` (its id, ``p00-baseline``, or its
        topics' token, ``p00_baseline``), by what follows
        ``/session/<token>/`` (``mood``, ``offer``, ``nico/face/image``)."""
        tokens = {
            record.get("session"): record.get("topic_name")
            for record in self.metadata.get("session", [])
        }
        token = tokens.get(name, name)
        prefix = f"/session/{token}/"
        found = {t[len(prefix):]: frame for t, frame in self.topics.items() if t.startswith(prefix)}
        if not found:
            raise KeyError(f"{name!r}: no session of the recording has that id or token")
        return found

    def __repr__(self) -> str:
        return f"Recording({str(self.path)!r}, topics={len(self.topics)})"


def _table(rows: list[dict[str, Any]]) -> Any:
    try:
        import pandas as pd
    except ImportError:
        return rows
    frame = pd.DataFrame.from_records(rows)
    frame.index = pd.to_datetime(frame["log_time"], unit="ns", utc=True).rename("time")
    return frame


def read_recording(path: StrPath, topics: Iterable[str] | None = None) -> Recording:
    """The recording at `path` (written by ``affcore run --record`` or
    ``affcore.run(record=...)``, in either encoding) as a
    :class:`Recording`: one DataFrame per topic (only `topics`, if given),
    and its metadata. A missing file raises FileNotFoundError, an
    unreadable one OSError, one that is not a finished recording (cut off:
    ``affcore recover`` rebuilds it) or whose messages do not decode
    ValueError, each naming the file."""
    return Recording(path, topics)
