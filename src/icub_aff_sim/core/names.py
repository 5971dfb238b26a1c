"""The experiment's names: actions, manipulators and objects, with the published ids.

Knows nothing of MuJoCo or files. Ids follow the published 2017 dataset
(docs/reference.md section 2): straight 1, arched ("fortyfive") 2, bent 3, pear 4, lemon 5,
wball 6, ylego 7, hook 8, stick 9, rake 10; actions tapFromRight 1, tapFromLeft 2,
draw 3, push 4.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from .errors import UnknownNameError


class Action(enum.Enum):
    """The four actions, valued by their published numeric id."""

    TAP_FROM_RIGHT = 1
    TAP_FROM_LEFT = 2
    DRAW = 3
    PUSH = 4

    @property
    def label(self) -> str:
        """The published name, e.g. ``tapFromRight``."""
        return _ACTION_LABELS[self]

    @classmethod
    def parse(cls, name: str | int | Action) -> Action:
        """An Action from its published name, its id, or itself."""
        if isinstance(name, Action):
            return name
        if isinstance(name, int) or (isinstance(name, str) and name.isdigit()):
            try:
                return cls(int(name))
            except ValueError:
                pass
        for action, label in _ACTION_LABELS.items():
            if name == label:
                return action
        raise UnknownNameError(
            f"unknown action {name!r}; known actions: {', '.join(ACTION_NAMES)}"
        )


_ACTION_LABELS = {
    Action.TAP_FROM_RIGHT: "tapFromRight",
    Action.TAP_FROM_LEFT: "tapFromLeft",
    Action.DRAW: "draw",
    Action.PUSH: "push",
}
ACTION_NAMES: tuple[str, ...] = tuple(_ACTION_LABELS[a] for a in Action)


@dataclass(frozen=True)
class Manipulator:
    """A hand posture or a tool held in the hand.

    Attributes:
        name: our name (``straight``, ``arched``, ``bent``, ``stick``, ``rake``, ``hook``).
        kind: ``"hand"`` or ``"tool"``.
        published_id: numeric id in the published dataset.
        published_name: name in the published dataset (``fortyfive`` for arched).
    """

    name: str
    kind: str
    published_id: int
    published_name: str
    family: bool = False  # a generated tool of the run's [tool_family] (published id 0)

    @property
    def is_tool(self) -> bool:
        return self.kind == "tool"


@dataclass(frozen=True)
class ObjectKind:
    """An object on the table, with its published id (None if not in the hand set)."""

    name: str
    published_id: int | None


POSTURES: dict[str, Manipulator] = {
    "straight": Manipulator("straight", "hand", 1, "straight"),
    "arched": Manipulator("arched", "hand", 2, "fortyfive"),
    "bent": Manipulator("bent", "hand", 3, "bent"),
}
TOOLS: dict[str, Manipulator] = {
    "stick": Manipulator("stick", "tool", 9, "stick"),
    "rake": Manipulator("rake", "tool", 10, "rake"),
    "hook": Manipulator("hook", "tool", 8, "hook"),
}
#: The built-in manipulators (read-only); a run's generated tools are in its
#: models/catalog.ToolCatalog.
MANIPULATORS: Mapping[str, Manipulator] = MappingProxyType({**POSTURES, **TOOLS})

OBJECTS: dict[str, ObjectKind] = {
    "pear": ObjectKind("pear", 4),
    "lemon": ObjectKind("lemon", 5),
    "wball": ObjectKind("wball", 6),
    "ylego": ObjectKind("ylego", 7),
    "ycup": ObjectKind("ycup", None),
    # the 2016 tool dataset's other objects: none is in the published 2017 data, which
    # numbers only the objects above (docs/reference.md section 2)
    "bball": ObjectKind("bball", None),
    "ocup": ObjectKind("ocup", None),
    "orange": ObjectKind("orange", None),
    "plego": ObjectKind("plego", None),
    "sycup": ObjectKind("sycup", None),
    "yball": ObjectKind("yball", None),
}

SHAPES: tuple[str, ...] = (*MANIPULATORS, *OBJECTS)

# The 13 descriptors of docs/reference.md section 4, in order; the network uses all but
# convexity_defects.
DESCRIPTORS: tuple[str, ...] = (
    "convexity",
    "eccentricity",
    "compactness",
    "circularity",
    "squareness",
    "convexity_defects",
    "nu20",
    "nu11",
    "nu02",
    "nu30",
    "nu21",
    "nu12",
    "nu03",
)
NETWORK_DESCRIPTORS: tuple[str, ...] = tuple(d for d in DESCRIPTORS if d != "convexity_defects")


def lookup(table: dict, kind: str, name: str):
    """``table[name]``, or UnknownNameError naming the ``kind`` and listing the known names."""
    try:
        return table[name]
    except (KeyError, TypeError):
        raise UnknownNameError(
            f"unknown {kind} {name!r}; known {kind}s: {', '.join(table)}"
        ) from None


def manipulator(name: str) -> Manipulator:
    """The built-in manipulator of that name, or UnknownNameError listing them (a run's
    generated tools: ToolCatalog.manipulator)."""
    return lookup(MANIPULATORS, "manipulator", name)


def object_kind(name: str) -> ObjectKind:
    """The object of that name, or UnknownNameError listing the known ones."""
    return lookup(OBJECTS, "object", name)
