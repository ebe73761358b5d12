"""The mission loop: image, predict, fuse, plan, fly, until the budget is spent.

Every image taken at a planned pose is a training image (as in the paper, the start pose too).
With a continuous sensor stream, images between waypoints are mapped but not kept for training.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ippal.acquisition.signal import UncertaintySignal
from ippal.core.errors import IppalError
from ippal.core.progress import Progress
from ippal.mapping.prior import UnobservedPrior
from ippal.mapping.terrain import Observation, TerrainMap
from ippal.mission.config import MissionConfig
from ippal.mission.perception import Perception
from ippal.mission.predictions import predictive_entropy
from ippal.planning.base import MissionContext, Planner, PlannerState
from ippal.uav.camera import Camera
from ippal.uav.flight import flight_time
from ippal.world.world import World

logger = logging.getLogger(__name__)


@dataclass
class FlightLog:
    """What happened: imaged poses (N, 3), the images, per-leg costs, per-decision planning times and
    the unobserved prior each decision used (acquisition-layer units); ``predicted`` (H, W) uint8 classes,
    ``entropy`` and ``scores`` (H, W) float32 are what perception made of each collected image."""

    poses: list[np.ndarray] = field(default_factory=list)
    images: list[np.ndarray] = field(default_factory=list)
    budget_left_s: list[float] = field(default_factory=list)
    leg_costs_s: list[float] = field(default_factory=list)
    plan_ms: list[float] = field(default_factory=list)
    priors: list[float] = field(default_factory=list)
    predicted: list[np.ndarray] = field(default_factory=list)
    entropy: list[np.ndarray] = field(default_factory=list)
    scores: list[np.ndarray] = field(default_factory=list)
    stream_images: int = 0
    stop_reason: str = ""

    @property
    def path_length_m(self) -> float:
        p = np.asarray(self.poses)
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def start_pose(cfg: MissionConfig, camera: Camera, world: World) -> np.ndarray:
    """The configured start pose; an explicit [x, y] outside the world is an error."""
    z = camera.config.altitude_m
    x0, y0, x1, y1 = camera.pose_bounds(world.size_m)
    if isinstance(cfg.start, str):
        x = {"top_left": x0, "bottom_left": x0, "top_right": x1, "bottom_right": x1, "centre": 0.5 * (x0 + x1)}
        y = {"top_left": y0, "top_right": y0, "bottom_left": y1, "bottom_right": y1, "centre": 0.5 * (y0 + y1)}
        return np.array([x[cfg.start], y[cfg.start], z])
    sx, sy = (float(v) for v in cfg.start)
    w, h = world.size_m
    if not (0 <= sx <= w and 0 <= sy <= h):
        raise IppalError(
            f"config key 'mission.start' = [{sx}, {sy}]: the start pose lies outside the world "
            f"(x in [0, {w:.1f}] m, y in [0, {h:.1f}] m)"
        )
    _, used = camera.footprint((sx, sy, z), world.gsd_m, world.size_px)  # clip or reject per uav.camera
    return used


def fly(
    world: World,
    camera: Camera,
    context: MissionContext,
    planner: Planner,
    perception: Perception,
    tmap: TerrainMap,
    cfg: MissionConfig,
    score_name: str,
    unobserved_prior: float | UnobservedPrior,
    sensor_rate_hz: float = 0.0,
    label: str = "mission",
    signal: UncertaintySignal | None = None,
) -> FlightLog:
    """Fly one mission; fuses into ``tmap`` in place and returns the log.

    ``unobserved_prior`` is the score planners assume for cells never observed: a fixed value, or an
    :class:`UnobservedPrior` evaluated on ``tmap`` at every decision (a quantile of the observed cells).
    ``signal``, if given, accumulates every collected image's prediction and acquisition scores as
    perception made them in flight, against the world's labels at the imaged pose (the oracle's labels).

    Progress (:mod:`ippal.core.progress`): a bar over the flight-time budget (seconds flown of
    ``cfg.budget_s``, images collected) and a log line every minute, labelled ``label``.
    """

    def line(done: float, total: float, postfix: dict) -> str:
        return f"{label}: {done:.0f} of {total:.0f} s flown, {postfix.get('images', 0)} images"

    with Progress(cfg.budget_s, label, logger, unit="s", line=line) as progress:
        return _fly(
            world,
            camera,
            context,
            planner,
            perception,
            tmap,
            cfg,
            score_name,
            unobserved_prior if isinstance(unobserved_prior, UnobservedPrior) else UnobservedPrior(unobserved_prior),
            sensor_rate_hz,
            progress,
            signal,
        )


def _fly(
    world: World,
    camera: Camera,
    context: MissionContext,
    planner: Planner,
    perception: Perception,
    tmap: TerrainMap,
    cfg: MissionConfig,
    score_name: str,
    unobserved_prior: UnobservedPrior,
    sensor_rate_hz: float,
    progress: Progress,
    signal: UncertaintySignal | None = None,
) -> FlightLog:
    log = FlightLog()
    pose = start_pose(cfg, camera, world)
    budget = cfg.budget_s
    footprint = camera.footprint_size_m()
    planner.reset(context)
    while True:
        budget -= cfg.capture_time_s
        image, truth, used = camera.capture(world, pose)
        percept = perception.observe(image[None])[0]
        if signal is not None:
            signal.update(percept.probs[None], percept.scores[None], truth[None])
        rect = context.grid.footprint(used[0], used[1], footprint)
        tmap.fuse(Observation(rect, percept.probs, {score_name: percept.scores}, training=True))
        if perception.acquisition.uses_feature_database:  # a collected image is a training image
            perception.acquisition.add_training_features(percept.features[None])
        log.poses.append(used)
        log.images.append(image)
        log.predicted.append(percept.probs.argmax(axis=0).astype(np.uint8))
        log.entropy.append(predictive_entropy(percept.probs))
        log.scores.append(np.asarray(percept.scores, np.float32))
        log.budget_left_s.append(budget)
        progress.update(cfg.budget_s - budget, images=len(log.poses))
        if len(log.poses) >= cfg.max_images:
            log.stop_reason = f"max_images ({cfg.max_images}) reached"
            break
        started = time.perf_counter()
        prior = unobserved_prior.value(tmap, score_name)
        log.priors.append(prior)
        state = PlannerState(
            used, budget - cfg.capture_time_s, tmap, score_name, prior, percept.scores, len(log.poses) - 1
        )
        goal = planner.next_pose(state)
        log.plan_ms.append((time.perf_counter() - started) * 1000.0)
        if goal is None:
            log.stop_reason = "planner ended the mission (nothing affordable or pattern complete)"
            break
        goal = np.asarray(goal, dtype=float)
        cost = float(flight_time(used, goal, context.dynamics))
        x_lo, y_lo, x_hi, y_hi = context.bounds
        if not (x_lo - 1e-6 <= goal[0] <= x_hi + 1e-6 and y_lo - 1e-6 <= goal[1] <= y_hi + 1e-6):
            raise IppalError(
                f"planner '{planner.name}' returned pose {goal.round(3).tolist()} outside the "
                f"bounds x in [{x_lo:.2f}, {x_hi:.2f}], y in [{y_lo:.2f}, {y_hi:.2f}] (a planner bug)"
            )
        if cost > state.budget_s + 1e-9:
            raise IppalError(
                f"planner '{planner.name}' returned a leg of {cost:.2f} s with {state.budget_s:.2f} s "
                f"of budget left (a planner bug)"
            )
        if sensor_rate_hz > 0:
            log.stream_images += _stream(
                world, camera, context, perception, tmap, used, goal, sensor_rate_hz, score_name, footprint
            )
        log.leg_costs_s.append(cost)
        budget -= cost
        pose = goal
        if budget < cfg.capture_time_s:
            log.stop_reason = "budget spent"
            break
    return log


def _stream(
    world: World,
    camera: Camera,
    context: MissionContext,
    perception: Perception,
    tmap: TerrainMap,
    start: np.ndarray,
    goal: np.ndarray,
    rate_hz: float,
    score_name: str,
    footprint: tuple[float, float],
) -> int:
    """Map (not collect) images taken every v_max / rate metres along the leg, end points excluded."""
    spacing = context.dynamics.max_velocity_mps / rate_hz
    length = float(np.linalg.norm(goal - start))
    n = max(0, math.ceil(length / spacing) - 1)
    if n == 0:
        return 0
    fractions = np.arange(1, n + 1) / (n + 1)
    poses = start[None] + fractions[:, None] * (goal - start)[None]
    images = np.stack([camera.capture(world, p)[0] for p in poses])
    for p, percept in zip(poses, perception.observe(images), strict=True):
        rect = context.grid.footprint(p[0], p[1], footprint)
        tmap.fuse(Observation(rect, percept.probs, {score_name: percept.scores}, training=False))
    return n
