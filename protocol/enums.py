"""The vocabulary of the wire contract: families, robot modes, task states, roles, encodings,
and the strategies that robots and coordinator share."""

from __future__ import annotations

from enum import IntEnum, StrEnum

from protocol.errors import ProtocolError


class Family(StrEnum):
    """A message family; the value is its key chunk (`qswarm/<swarm>/<family>/...`)."""

    STATUS = "status"
    LOCALIZATION = "localization"
    TASK = "task"
    MOTION = "motion"
    INFO = "info"
    ROLES = "roles"
    GLOBAL = "global"
    QUANTUM = "quantum"
    UPDATE = "update"


class RobotMode(IntEnum):
    """What a robot is doing (`StatusUpdate.mode`)."""

    IDLE = 0
    ACTIVE = 1
    PAUSED = 2
    RETURNING = 3
    FAULT = 4
    DONE = 5


class TaskState(IntEnum):
    """The life cycle of a task (`TaskStatus.state`)."""

    OPEN = 0
    CLAIMED = 1
    IN_PROGRESS = 2
    DONE = 3
    FAILED = 4


class Role(IntEnum):
    """A robot's role in the swarm (`RoleAssignment.role`)."""

    WORKER = 0
    SCOUT = 1
    RELAY = 2
    LEADER = 3


_QUBITS = (2, 2, 3)
_LABELS = ("line", "plane", "plane+s")
_QUBIT_LABELS = (("x", "s"), ("x", "y"), ("x", "y", "s"))


class Encoding(IntEnum):
    """How a robot's position becomes a pure state (algorithm.md section 1).

    LINE: 2 qubits (x, s); PLANE: 2 qubits (x, y); PLANE_S: 3 qubits (x, y, s), where s is the
    proximity (success in target finding). Basis index = binary value, first qubit most significant.
    """

    LINE = 0
    PLANE = 1
    PLANE_S = 2

    @property
    def qubits(self) -> int:
        """Number of qubits q."""
        return _QUBITS[self]

    @property
    def dim(self) -> int:
        """Number of amplitudes d = 2**q."""
        return 1 << _QUBITS[self]

    @property
    def label(self) -> str:
        """The short name used on the command line: "line", "plane" or "plane+s"."""
        return _LABELS[self]

    @property
    def qubit_labels(self) -> tuple[str, ...]:
        """What each qubit encodes, most significant first: ("x", "s"), ("x", "y") or
        ("x", "y", "s")."""
        return _QUBIT_LABELS[self]

    @classmethod
    def labels(cls) -> tuple[str, ...]:
        """Every encoding's label, in value order: "line", "plane", "plane+s"."""
        return _LABELS

    @classmethod
    def from_label(cls, label: str) -> Encoding:
        """The encoding named `label`.

        Raises ProtocolError("encoding", ...) for a label other than "line", "plane", "plane+s".
        """
        try:
            return cls(_LABELS.index(label))
        except ValueError:
            allowed = ", ".join(repr(x) for x in _LABELS)
            reason = f"unknown label {label!r}; allowed: {allowed}"
            raise ProtocolError("encoding", reason) from None


class Strategy(StrEnum):
    """An update strategy of the A/B/C loop (docs/algorithm.md); the value is its name on the
    command line and in configs and results."""

    HYBRID = "hybrid"
    CPTP = "cptp"
    PURE_CPTP = "pure-cptp"

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Every strategy's name: "hybrid", "cptp", "pure-cptp"."""
        return tuple(member.value for member in cls)
