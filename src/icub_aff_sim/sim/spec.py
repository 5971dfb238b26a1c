"""What a trial is and what it gave: TrialSpec (its identity and seed) and TrialResult
(its status and measured effect, one row of the trials table)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from ..storage.schema import TrialStatus


@dataclass(frozen=True)
class TrialSpec:
    trial_id: str
    manipulator: str
    object: str
    action: str
    repetition: int
    seed: int


@dataclass
class TrialResult:
    spec: TrialSpec
    status: TrialStatus
    reason: str = ""
    init: tuple[float, float] = (float("nan"), float("nan"))
    final: tuple[float, float] = (float("nan"), float("nan"))
    touched: bool = False
    object_yaw: float = float("nan")
    friction: float = float("nan")
    mass: float = float("nan")
    sim_time: float = 0.0

    @property
    def effect(self) -> tuple[float, float]:
        return (self.final[0] - self.init[0], self.final[1] - self.init[1])

    def row(self) -> dict:
        """One row of the trials table (storage/schema.TRIAL_SCHEMA)."""
        dx, dy = self.effect
        return {
            **asdict(self.spec),
            "status": str(self.status),
            "reason": self.reason,
            "init_x": self.init[0], "init_y": self.init[1],
            "final_x": self.final[0], "final_y": self.final[1],
            "dx": dx, "dy": dy,
            "touched": bool(self.touched),
            "object_yaw": self.object_yaw,
            "friction": self.friction,
            "mass": self.mass,
            "sim_time": self.sim_time,
        }
