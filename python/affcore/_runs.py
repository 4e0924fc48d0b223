"""Scenario runs from Python: ``run`` runs one as ``affcore run`` does, and
``read_run`` reads a run's output folder back as Python objects."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import _native
from ._progress import Lines
from ._types import StrPath

if TYPE_CHECKING:
    from ._gwr import GWR, GammaGWR

#: The list of files a run wrote, kept in its output folder.
MANIFEST = ".affcore-outputs.json"


def run(
    scenario: StrPath | None = None,
    out: StrPath | None = None,
    *,
    seed: int | None = None,
    threads: int | None = None,
    record: StrPath | None = None,
    record_encoding: str | None = None,
    shard: str | None = None,
    backend: str | None = None,
    progress: bool = False,
) -> Run:
    """Runs `scenario` (a scenario file; the default scenario, the paper end
    to end, when None) as ``affcore run`` does and returns its outputs as a
    :class:`Run`.

    out: the output folder (default ``runs/<scenario name>/``). seed:
    replaces the scenario's. threads: worker threads, sized by the first
    run or fit in a process (results do not depend on them). record: an
    MCAP file to record the study's sessions to; record_encoding: ``"ros2"``
    (CDR, the default) or ``"json"``. shard: ``"I/N"``, play part
    I of N of the crowd. backend: ``"cpu"``, ``"wgpu"`` or ``"auto"``, the
    batched search's back-end. progress: show each stage's progress (its
    count, rate and time left) on standard error, as a tqdm bar when tqdm
    is installed, else a line a second. The interpreter lock is released
    while the engine runs. Ctrl-C (KeyboardInterrupt) stops the run at its
    next chunk boundary, as SIGINT stops ``affcore run``: the study's
    recording is closed whole, the outputs are staged as for any
    unfinished run (the output folder keeps what it had), and
    KeyboardInterrupt is raised. A file that is not a scenario (not TOML, an unknown
    section or field, a value of the wrong type) raises ValueError, a
    missing one FileNotFoundError, an unreadable one OSError. A scenario
    that reads but does not make a run (a check that fails, a network file
    of other parameters, shard without a crowd) raises ValueError before
    anything is written; a file that cannot be read or written raises the
    OSError of its kind; a run that fails once started, on anything else,
    RuntimeError. Each message is the engine's, which names the file, the
    field and the value."""

    def as_path(p: StrPath | None) -> str | None:
        return None if p is None else str(p)

    display = _RunProgress() if progress else None
    try:
        _, folder = _native.run(
            as_path(scenario),
            as_path(out),
            seed,
            threads,
            as_path(record),
            shard,
            backend,
            record_encoding,
            display,
        )
    finally:
        if display is not None:
            display.close()
    return read_run(folder)


class _RunProgress:
    """The progress of ``run(progress=True)``: one bar per stage (what the
    engine counts: samples, sessions, episodes, ...), tqdm's when tqdm is
    installed, else a line on standard error at most every second."""

    def __init__(self) -> None:
        try:
            from tqdm.auto import tqdm
        except ImportError:
            tqdm = None
        self._tqdm: Any = tqdm
        self._bar: Any = None
        self._lines: Lines | None = None
        self._unit: str | None = None

    def __call__(self, unit: str, position: int, length: int, finished: bool) -> None:
        if unit != self._unit:
            self.close()
            self._unit = unit
            if self._tqdm is None:
                self._lines = Lines("affcore:", unit)
            else:
                self._bar = self._tqdm(total=length or None, unit=f" {unit}", file=sys.stderr)
        if self._bar is not None:
            if length and self._bar.total != length:
                self._bar.total = length
            self._bar.update(position - self._bar.n)
        elif self._lines is not None:
            self._lines(position, length, finished)
        if finished:
            self.close()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        self._lines = None
        self._unit = None


def _manifest_files(manifest: Path) -> list[str]:
    """The relative paths `manifest` lists, each checked to be one."""
    try:
        files = json.loads(manifest.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{manifest}: not a run's list of outputs: {e}") from None
    if not isinstance(files, list):
        raise ValueError(f"{manifest}: a list of file names, not {type(files).__name__}")
    for i, name in enumerate(files):
        parts = Path(name).parts if isinstance(name, str) else ()
        if (
            not isinstance(name, str)
            or not name
            or Path(name).is_absolute()
            or ".." in parts
            or "\\" in name
        ):
            raise ValueError(
                f"{manifest}: entry {i} = {name!r}: a path relative to the run's folder, "
                "without `..`"
            )
    return files


def _read_table(path: Path) -> Any:
    try:
        import pandas
    except ImportError:
        with open(path, newline="") as f:
            return list(csv.DictReader(f))
    return pandas.read_csv(path)


class Run:
    """A run's outputs, read from its folder.

    Attributes
    ----------
    folder : pathlib.Path
    summary : dict
        ``summary.json``: the scenario, the seed, every network's figures
        and each experiment's summary.
    results : dict
        Every other JSON file but networks, by its path in the folder
        without ``.json`` (``"results"``, ``"pretrain/results"``, ...).
    tables : dict
        Every CSV file by its path without ``.csv``, as a pandas DataFrame
        (a list of dicts of strings without pandas).
    networks : dict
        Every network file by network name, as a path; ``network(name)``
        loads one.
    files : list of str
        Every file the run wrote (relative paths).
    """

    def __init__(self, folder: StrPath) -> None:
        self.folder = Path(folder)
        summary = self.folder / "summary.json"
        if not summary.is_file():
            raise FileNotFoundError(f"{summary}: not there; is {self.folder} a run's output folder?")
        manifest = self.folder / MANIFEST
        if manifest.is_file():
            files = _manifest_files(manifest)
        else:
            files = sorted(
                str(p.relative_to(self.folder)) for p in self.folder.rglob("*") if p.is_file()
            )
        # Only files inside the folder are read: a name or a link that leads
        # out of it (a manifest edited or planted, a symbolic link) is refused.
        inside = self.folder.resolve()
        for name in files:
            target = (self.folder / name).resolve()
            if target != inside and inside not in target.parents:
                raise ValueError(
                    f"{self.folder / name}: leads outside the run's folder (to {target}); "
                    "a run's outputs are files inside it"
                )
        self.files = [f for f in files if (self.folder / f).is_file()]
        self.summary = json.loads(summary.read_text())
        self.results: dict[str, Any] = {}
        self.tables: dict[str, Any] = {}
        self.networks: dict[str, Path] = {}
        for name in self.files:
            path = self.folder / name
            if name.endswith(".gwr.json"):
                self.networks[name[: -len(".gwr.json")]] = path
            elif name.endswith(".json") and name != "summary.json":
                self.results[name[: -len(".json")]] = json.loads(path.read_text())
            elif name.endswith(".csv"):
                self.tables[name[: -len(".csv")]] = _read_table(path)

    def network(self, name: str) -> GWR | GammaGWR:
        """The network `name` (``"perception-gwr"``, ``"patient"``, ...) as a
        GWR or GammaGWR."""
        from ._gwr import load

        if name not in self.networks:
            raise KeyError(f"{name!r}: the run has networks {sorted(self.networks)}")
        return load(self.networks[name])

    @property
    def report(self) -> str:
        """``report.md``'s text."""
        return (self.folder / "report.md").read_text()

    def __repr__(self) -> str:
        return (
            f"Run({str(self.folder)!r}, scenario={self.summary.get('scenario')!r}, "
            f"networks={sorted(self.networks)}, tables={sorted(self.tables)})"
        )


def read_run(folder: StrPath) -> Run:
    """The outputs in `folder` (written by ``affcore run`` or ``run``) as a
    :class:`Run`. Only files inside `folder` are read: a list of outputs
    that names a path outside it (absolute, or through ``..``), or a file
    that is a symbolic link leading out of it, raises ValueError naming
    the entry; a folder without ``summary.json`` raises FileNotFoundError."""
    return Run(folder)
