"""The manipulators a run knows: the built-in hands and tools, and its generated tools.

A :class:`ToolCatalog` is a value, made once per run (:meth:`ToolCatalog.of_run`) and
passed to what builds scenes, plans actions, draws noise or names rows; worker
processes receive it with their task. Nothing here is patched at run time, so two runs
with different families can be used side by side in one process.

A run's generated tools are in ``RUN/assets/tools``: one MJCF per tool and the parameter
table ``family.csv`` (every candidate, accepted or rejected, with its reason), written
by sim/tool_family.py and read here.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

from ..core.errors import DatasetError, UnknownNameError
from ..core.names import MANIPULATORS, OBJECTS, Manipulator, lookup
from ..storage.rundir import ToolsDir, as_run

#: family.csv's columns, in order.
COLUMNS = ("candidate", "name", "status", "reason", "head", "shaft_length", "head_length",
           "head_angle", "blade_drop", "radius", "mass", "z_shift", "draw_clearance")
#: The parameters of a tool (family.csv columns, in metres and degrees).
PARAMETERS = ("head", "shaft_length", "head_length", "head_angle", "blade_drop", "radius", "mass")


@dataclass(frozen=True)
class GeneratedTool:
    """A tool of a run's family: its model file, the plan offsets its geometry needs [m]
    (sim/tool_family.check_tool) and its parameters (PARAMETERS)."""

    name: str
    model: Path
    z_shift: float
    draw_clearance: float
    parameters: tuple[tuple[str, str | float], ...]


@dataclass(frozen=True)
class ToolCatalog:
    """The built-in manipulators and a run's generated tools (``family``, in order)."""

    family: tuple[GeneratedTool, ...] = ()
    #: name -> Manipulator: the built-in ones, then the family's (published id 0); derived
    #: from ``family``, a plain dict, so the catalog pickles
    _table: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        clash = sorted({t.name for t in self.family} & (set(MANIPULATORS) | set(OBJECTS)))
        if clash:
            raise UnknownNameError(f"family tool names {clash} clash with built-in names")
        object.__setattr__(self, "_table", {**MANIPULATORS, **{
            t.name: Manipulator(t.name, "tool", 0, t.name, family=True) for t in self.family}})

    @classmethod
    def builtin(cls) -> ToolCatalog:
        return _BUILTIN

    @classmethod
    def from_tools_dir(cls, folder: Path | ToolsDir | None) -> ToolCatalog:
        """The catalog of a RUN/assets/tools folder; None, or a folder without a
        family.csv: the built-in manipulators only."""
        if folder is None:
            return _BUILTIN
        tools = folder if isinstance(folder, ToolsDir) else ToolsDir(Path(folder))
        if not tools.table.is_file():
            return _BUILTIN
        family = tuple(
            GeneratedTool(row["name"], tools.model(row["name"]), float(row["z_shift"]),
                          float(row["draw_clearance"]),
                          tuple((k, row[k] if k == "head" else float(row[k])) for k in PARAMETERS))
            for row in read_family(tools) if row["status"] == "accepted")
        return cls(family)

    @classmethod
    def of_run(cls, run) -> ToolCatalog:
        """The catalog of a run (a RunDir or its path); None: the built-in one."""
        return _BUILTIN if run is None else cls.from_tools_dir(as_run(run).tools)

    @property
    def family_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.family)

    def manipulator(self, name: str) -> Manipulator:
        """The manipulator of that name, or UnknownNameError listing the known ones."""
        return lookup(self._table, "manipulator", name)

    def is_tool(self, name: str) -> bool:
        return self.manipulator(name).is_tool

    def check_shape(self, name: str) -> str:
        """``name`` if it is a manipulator of this catalog or an object, else
        UnknownNameError listing all shapes."""
        shapes = (*self._table, *OBJECTS)
        if name not in shapes:
            raise UnknownNameError(f"unknown shape {name!r}; known shapes: {', '.join(shapes)}")
        return name

    def generated(self, name: str) -> GeneratedTool:
        """The family tool of that name; UnknownNameError when it is not one."""
        for tool in self.family:
            if tool.name == name:
                return tool
        raise UnknownNameError(f"{name!r} is not a tool of this run's family; known: "
                               f"{', '.join(self.family_names) or 'none'}")

    def model_path(self, name: str) -> Path | None:
        """The MJCF of a family tool; None for a built-in manipulator (assets/)."""
        return self.generated(name).model if self.manipulator(name).family else None

    def parameters(self, name: str) -> dict:
        return dict(self.generated(name).parameters)


_BUILTIN = ToolCatalog()


def read_family(folder: Path | ToolsDir) -> list[dict]:
    """The rows of a family.csv (values as written: strings)."""
    path = (folder if isinstance(folder, ToolsDir) else ToolsDir(Path(folder))).table
    try:
        with path.open(newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as exc:
        raise DatasetError(f"cannot read {path}: {exc.strerror or exc}") from None
    if rows and set(COLUMNS) - set(rows[0]):
        raise DatasetError(f"{path} lacks columns {sorted(set(COLUMNS) - set(rows[0]))}")
    return rows


__all__ = ["ToolCatalog", "GeneratedTool", "read_family", "COLUMNS", "PARAMETERS"]
