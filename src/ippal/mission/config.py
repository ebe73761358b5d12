"""The ``mission`` config section."""

from __future__ import annotations

from dataclasses import dataclass

from ippal.config.schema import check

CORNERS = ("top_left", "top_right", "bottom_left", "bottom_right", "centre")


@dataclass(frozen=True)
class MissionConfig:
    budget_s: float = 600.0
    """Flight-time budget of one mission in seconds."""
    start: str | tuple[float, float] = "top_left"
    """A corner of the world (the pose whose footprint touches it) or [x, y] in metres."""
    capture_time_s: float = 0.0
    """Time spent taking each image (hovering); 0 as in the paper."""
    max_images: int = 1000
    """Safety stop for a planner that never ends."""

    def __post_init__(self) -> None:
        check(self.budget_s > 0, self, "budget_s", "a positive flight-time budget in seconds")
        check(self.capture_time_s >= 0, self, "capture_time_s", "a non-negative time in seconds")
        check(
            self.budget_s >= self.capture_time_s,
            self,
            "budget_s",
            f"at least the time to take one image (capture_time_s = {self.capture_time_s} s)",
        )
        check(
            not isinstance(self.start, str) or self.start in CORNERS,
            self,
            "start",
            f"one of {list(CORNERS)} or [x, y] in metres",
        )
        check(self.max_images >= 1, self, "max_images", "at least 1")
