"""Results from elsewhere into a grid's folder: another machine's report, or a committed one.

A report's ``runs.json`` (:func:`rewdecomp.studies.mujoco_table.report.write_report`) holds
every run's result record. :func:`import_results` writes each finished run of it back as
``OUT/runs/ENV/ALGO/seedS/result.json``, so that the grid skips those runs and the next report
counts them beside the ones trained here. What the folder already holds is never overwritten.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import Any

from rewdecomp.studies.mujoco_table.grid import RESULT_NAME, RunSpec, read_result, write_result
from rewdecomp.training.agent import CHECKPOINT_NAME
from rewdecomp.training.config import ConfigError

#: The fields every imported record must have, and their types.
REQUIRED: dict[str, type] = {
    "algo": str,
    "env": str,
    "seed": int,
    "steps": int,
    "status": str,
    "key": str,
}
_KIND = {str: "a string", int: "an integer"}
#: Fields a record may hold that say nothing about the run (dropped before comparing).
VOLATILE = ("traceback",)


@dataclasses.dataclass
class ImportSummary:
    """What :func:`import_results` did with each record, by run key."""

    imported: list[str] = dataclasses.field(default_factory=list)
    present: list[str] = dataclasses.field(default_factory=list)
    """Already in the folder with the same record."""
    kept: list[tuple[str, str]] = dataclasses.field(default_factory=list)
    """(key, why): the folder holds another result or a run in progress, left as it is."""
    skipped: list[tuple[str, str]] = dataclasses.field(default_factory=list)
    """(key, why): not a finished run (failed runs are trained again, not imported)."""

    def lines(self, source: str | os.PathLike[str]) -> list[str]:
        """A human-readable account, one line per kind of outcome."""
        out = [f"{source}: {len(self.imported)} run(s) imported, {len(self.present)} already here"]
        out += [f"  kept the local {key}: {why}" for key, why in self.kept]
        out += [f"  not imported {key}: {why}" for key, why in self.skipped]
        return out


def read_records(source: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The records of a report's ``runs.json``, checked field by field."""
    path = Path(source)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file (expected a report's runs.json)") from None
    except json.JSONDecodeError as exc:
        raise ConfigError(
            f"{path} is not valid JSON ({exc}); expected a report's runs.json"
        ) from None
    if not isinstance(data, list):
        raise ConfigError(
            f"{path} holds a JSON {type(data).__name__}; a report's runs.json is a list of "
            "run records"
        )
    for i, record in enumerate(data):
        where = f"{path}, record {i}"
        if not isinstance(record, dict):
            raise ConfigError(f"{where} is {record!r}, expected an object")
        for name, kind in REQUIRED.items():
            if name not in record:
                raise ConfigError(f"{where} has no {name!r} (a run record has {sorted(REQUIRED)})")
            value = record[name]
            if not isinstance(value, kind) or isinstance(value, bool):
                raise ConfigError(f"{where}: {name!r} is {value!r}, expected {_KIND[kind]}")
        expected = _spec(record).key
        if record["key"] != expected:
            raise ConfigError(
                f"{where}: key {record['key']!r} does not match its env, algo and seed "
                f"({expected!r})"
            )
        parts = Path(record["key"]).parts
        if Path(record["key"]).is_absolute() or any(p in ("", ".", "..") for p in parts):
            raise ConfigError(f"{where}: key {record['key']!r} is not a relative run folder")
    return data


def _spec(record: dict[str, Any]) -> RunSpec:
    """The grid's run of ``record`` (its key and folder are the grid's)."""
    return RunSpec(record["algo"], record["env"], record["seed"], record["steps"])


def _comparable(record: dict[str, Any]) -> dict[str, Any]:
    return json.loads(
        json.dumps({k: v for k, v in record.items() if k not in VOLATILE}, default=str)
    )


def import_results(source: str | os.PathLike[str], out: str | os.PathLike[str]) -> ImportSummary:
    """Write each finished run of the report ``source`` (its runs.json) into ``out``'s run
    folders, unless the folder already holds a result or a run in progress."""
    summary = ImportSummary()
    for record in read_records(source):
        key = record["key"]
        if record["status"] != "done":
            summary.skipped.append((key, f"its status is {record['status']!r}, not 'done'"))
            continue
        folder = _spec(record).folder(out)
        local = read_result(folder)
        if local is not None:
            if _comparable(local) == _comparable(record):
                summary.present.append(key)
            else:
                summary.kept.append((key, f"{folder / RESULT_NAME} holds another result"))
            continue
        if (folder / RESULT_NAME).exists():
            summary.kept.append((key, f"{folder / RESULT_NAME} is not valid JSON"))
            continue
        if (folder / CHECKPOINT_NAME).exists():
            summary.kept.append((key, f"{folder} holds a run in progress (its checkpoint)"))
            continue
        folder.mkdir(parents=True, exist_ok=True)
        write_result(folder, {k: v for k, v in record.items() if k not in VOLATILE})
        summary.imported.append(key)
    return summary
