"""Scenarios as Python objects: load a built-in or a file, change anything (copters, poses,
behaviour parameters, schedules, the channel), validate, run, save as TOML.

>>> s = finken.Scenario.load("real-2")
>>> s.set("channel.enabled", False).set("copters[1].position", [3.0, 1.2])
>>> s.copter("a")["schedule"] = {"kind": "cumulative", "gap_ms": 50.0, "jitter_ms": 50.0}
>>> s.validate()              # ScenarioError naming the field, if something is wrong
>>> finken.run(s, seed=3)

A scenario is its TOML as nested dicts and lists (`s.data`); every key is the scenario
file's (see `arenas/scenarios/*.toml` and finken_sim::scenario::Scenario). Validation is the
Rust simulator's, the same as for files.
"""

from __future__ import annotations

import copy
import json
import re
from os import PathLike
from typing import Any

from finken import _finken

_PATH = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")


def _split(path: str) -> list[str | int]:
    if not isinstance(path, str) or not path:
        raise TypeError(f"a field path is a non-empty str like 'copters[0].position', not {path!r}")
    parts: list[str | int] = []
    for segment in path.split("."):
        if not segment:
            raise ValueError(f"bad field path {path!r}: empty segment")
        k = 0
        for m in _PATH.finditer(segment):
            if m.start() != k:
                break
            parts.append(m.group(1) if m.group(1) is not None else int(m.group(2)))
            k = m.end()
        if k != len(segment):
            raise ValueError(f"bad field path {path!r} near {segment[k:]!r}")
    return parts


class Scenario:
    """A scenario you can change. Methods that change it return it, so calls chain."""

    def __init__(self, data: dict[str, Any], origin: str = "<python scenario>"):
        if not isinstance(data, dict):
            raise TypeError(f"data must be a dict, not {type(data).__name__}")
        self.data: dict[str, Any] = data
        """The scenario's TOML as nested dicts and lists."""
        self.origin = origin
        """Where it came from (a built-in, a file): names it in errors and anchors a relative
        arena path."""

    # ---- loading and saving ----------------------------------------------------------

    @classmethod
    def load(cls, name_or_path: str | PathLike[str]) -> "Scenario":
        """A built-in scenario (`finken.scenarios()`) or a scenario file."""
        if not isinstance(name_or_path, (str, PathLike)):
            raise TypeError(f"expected a name or a path, not {type(name_or_path).__name__}")
        text, origin = _finken.scenario_source(str(name_or_path))
        return cls.from_toml(text, origin)

    @classmethod
    def from_toml(cls, text: str, origin: str | None = None) -> "Scenario":
        """A scenario from TOML text (not yet validated: see `validate`)."""
        if not isinstance(text, str):
            raise TypeError(f"text must be a str, not {type(text).__name__}")
        origin = origin or "<python scenario>"
        return cls(json.loads(_finken.toml_to_json(text, origin)), origin)

    def to_toml(self) -> str:
        """The scenario as TOML text, as a scenario file holds it."""
        try:
            js = json.dumps(self.data, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise ValueError(f"the scenario holds a value TOML cannot store: {e}") from None
        return _finken.json_to_toml(js)

    def save(self, path: str | PathLike[str]) -> None:
        """Writes the scenario as a TOML file (`finken run FILE` runs it)."""
        with open(path, "w", encoding="utf-8") as f:
            f.write(self.to_toml())

    def validate(self) -> "Scenario":
        """Checks the scenario as the simulator will; raises ScenarioError (with `field`)."""
        _finken.check_text(self.to_toml(), self.origin)
        return self

    def copy(self) -> "Scenario":
        """An independent copy."""
        return Scenario(copy.deepcopy(self.data), self.origin)

    # ---- fields ----------------------------------------------------------------------

    def get(self, path: str, default: Any = KeyError) -> Any:
        """The value at a field path like `copters[0].behaviour.kind`."""
        node: Any = self.data
        for p in _split(path):
            try:
                node = node[p]
            except (KeyError, IndexError, TypeError):
                if default is KeyError:
                    raise KeyError(f"{path!r}: no such field in the scenario") from None
                return default
        return node

    def set(self, path: str, value: Any) -> "Scenario":
        """Sets the value at a field path, creating tables on the way (`channel.enabled`)."""
        parts = _split(path)
        node: Any = self.data
        for p, nxt in zip(parts, parts[1:]):
            if isinstance(p, int):
                if not isinstance(node, list) or p >= len(node):
                    raise IndexError(f"{path!r}: index {p} out of range")
                node = node[p]
            else:
                if not isinstance(node, dict):
                    raise TypeError(f"{path!r}: {p!r} is not inside a table")
                node = node.setdefault(p, [] if isinstance(nxt, int) else {})
        last = parts[-1]
        if isinstance(last, int):
            if not isinstance(node, list) or last >= len(node):
                raise IndexError(f"{path!r}: index {last} out of range")
        elif not isinstance(node, dict):
            raise TypeError(f"{path!r}: {last!r} is not inside a table")
        node[last] = value
        return self

    def __getitem__(self, key: str) -> Any:
        return self.data[key]

    def __setitem__(self, key: str, value: Any) -> None:
        self.data[key] = value

    def __repr__(self) -> str:
        return f"Scenario({self.name!r}, {len(self.copters)} copters, {self.get('duration_s', '?')} s)"

    @property
    def name(self) -> str:
        """The scenario's name."""
        return str(self.data.get("name", ""))

    @property
    def copters(self) -> list[dict[str, Any]]:
        """The copters' tables, in order (change them in place)."""
        return self.data.setdefault("copters", [])

    def copter(self, id: str) -> dict[str, Any]:
        """The table of the copter with this id."""
        for c in self.copters:
            if c.get("id") == id:
                return c
        raise KeyError(f"no copter {id!r} (there are {[c.get('id') for c in self.copters]})")

    def add_copter(self, id: str, position: list[float], **fields: Any) -> "Scenario":
        """Adds a copter (any copter keys as keyword arguments: mode, behaviour, schedule ...)."""
        if any(c.get("id") == id for c in self.copters):
            raise ValueError(f"a copter {id!r} exists already")
        self.copters.append({"id": id, "position": list(position), **fields})
        return self

    def remove_copter(self, id: str) -> "Scenario":
        """Removes the copter with this id."""
        self.copters.remove(self.copter(id))
        return self

    def set_all(self, key: str, value: Any) -> "Scenario":
        """Sets a key on every copter (for example `schedule` or `filter`)."""
        for i in range(len(self.copters)):
            self.set(f"copters[{i}].{key}", copy.deepcopy(value))
        return self

    def channel(self, on: bool) -> "Scenario":
        """Turns the acoustic channel (crosstalk) on or off."""
        return self.set("channel.enabled", bool(on))
