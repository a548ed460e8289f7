"""An evaluation's per-episode records, kept on disk as it goes, so that an interrupted
``airhockey evaluate`` can resume.

The file is JSON Lines: a header ``{"airhockey_evaluate_records": 1, "arguments": {...}}`` (the
arguments that fix the episodes' results: task, robot, agent, episodes, seed, noise,
fixed_step_time), then one ``RunTaskEpisode`` record per finished episode, in the order they
finished. Each record is appended and flushed as soon as its episode ends, under an exclusive lock,
so worker processes can share the file. JSON keeps floats exactly, so a record read back equals
the one written.

Resuming reads the finished episodes back and refuses a file whose header names other arguments
(its episodes would not be this run's). A last line cut short by the interruption is dropped.
"""

import fcntl
import json
import os
from pathlib import Path

FORMAT_KEY = "airhockey_evaluate_records"
VERSION = 1


def records_path_for(json_path) -> Path:
    """Where the records of a run whose result goes to ``json_path`` are kept: ``X.json`` ->
    ``X.records.jsonl`` beside it."""
    path = Path(json_path)
    return path.with_name(f"{path.stem}.records.jsonl")


def append_record(path, record: dict) -> None:
    """Appends one episode record to the records file at ``path`` (any process)."""
    line = json.dumps(record) + "\n"
    with open(path, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)  # one whole line per writer, whatever the other workers do
        try:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


class EpisodeRecords:
    """The records file of one evaluation run. ``resume``: continue the file at ``path`` (it must
    have been written with the same ``arguments``); else start it over. ``done`` maps the episode
    index to its record for the episodes already finished."""

    def __init__(self, path, arguments: dict, resume: bool):
        self.path = Path(path)
        self.arguments = dict(arguments)
        self.done = {}
        if resume and self.path.is_file():
            self._read()
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.write_text(json.dumps({FORMAT_KEY: VERSION, "arguments": self.arguments}) + "\n")

    def _read(self) -> None:
        text = self.path.read_text()
        lines = text.split("\n")
        complete = lines[:-1]  # what follows the last newline is a line cut short (or nothing)
        if lines[-1]:
            # the interruption cut the last record: drop it, so that appends start on a new line
            with open(self.path, "r+") as f:
                f.truncate(len(text) - len(lines[-1]))
        if not complete:
            raise ValueError(
                f"{self.path}: no header line; not an airhockey evaluate records file "
                f"(rerun without --resume to start over)"
            )
        try:
            header = json.loads(complete[0])
        except json.JSONDecodeError:
            header = None
        if not isinstance(header, dict) or header.get(FORMAT_KEY) != VERSION:
            raise ValueError(
                f"{self.path}: not an airhockey evaluate records file (version {VERSION}); rerun "
                f"without --resume to start over"
            )
        theirs = header.get("arguments", {})
        if theirs != self.arguments:
            differ = sorted(k for k in set(theirs) | set(self.arguments) if theirs.get(k) != self.arguments.get(k))
            detail = ", ".join(f"{k}: file {theirs.get(k)!r}, now {self.arguments.get(k)!r}" for k in differ)
            raise ValueError(
                f"{self.path} was written by a run with other arguments ({detail}); resume it with "
                f"the same arguments, or rerun without --resume to start over"
            )
        episodes = self.arguments.get("episodes")
        for number, line in enumerate(complete[1:], start=2):
            try:
                record = json.loads(line)
                k = record["episode"]
            except (json.JSONDecodeError, KeyError, TypeError):
                raise ValueError(
                    f"{self.path}, line {number}: not an episode record; the file is damaged "
                    f"(rerun without --resume to start over)"
                ) from None
            if not (isinstance(k, int) and 0 <= k < episodes) or k in self.done:
                raise ValueError(f"{self.path}, line {number}: episode {k!r} is out of range or repeated")
            self.done[k] = record
