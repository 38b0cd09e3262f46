"""Push-T expert: choose each push by simulating candidate pushes in a private copy of the physics.

Push-T has no floor friction model to speak of (space damping 0, i.e. bodies keep no velocity between
steps), so pushing is quasi-static and the pymunk sim is cheap enough to try many pushes per step. Instead of an
analytic pushing model, every decision:
1. samples contact points on the T's outline and pushes along their inward normal; a cheap quasi-static
   score (does this push move the block and turn it the way the pose error asks?) keeps a few of them;
2. simulates each kept candidate in a sandbox space set to the exact current state: approach (straight
   when that path is clear of the block, otherwise around it on a circle), push in small steps, back off;
3. executes the candidate (and the push length along it) that leaves the smallest pose error per step
   spent, then decides again from wherever the real env ended up.
Scoring in simulation takes care of everything an analytic model gets wrong near the end (the disc's PD
lag, the T's concave corners, pushes that graze a second face), which is what coverage > 95 % needs.

Seeded variation: transit speed, push speed, which extra candidates are tried, and a little Gaussian
noise on the executed targets (the plan is redone after every push, so the noise is corrected).
"""

from __future__ import annotations

import numpy as np
import pymunk
import shapely.geometry as sg
from gym_pusht.envs.pusht import PushTEnv

GOAL = np.array([256.0, 256.0, np.pi / 4])
AGENT_RADIUS = 15.0
GYRATION = 45.0  # px; turns the angle error into a length comparable with the position error
# The T's outline in body coordinates (bar 120x30 on top of a 30x90 stem), counter-clockwise in pymunk's
# y-down pixel frame as drawn; inward normals are computed from it.
T_OUTLINE = np.array(
    [(-60, 0), (60, 0), (60, 30), (15, 30), (15, 120), (-15, 120), (-15, 30), (-60, 30)], dtype=np.float64
)
CONTACT_SPACING = 10.0
DETOUR_RADIUS = 105.0  # > the T's reach from its centre of gravity (76.5) + the disc radius + margin


def _wrap(angle):
    return (angle + np.pi) % (2 * np.pi) - np.pi


def _rot(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def _contact_candidates() -> tuple[np.ndarray, np.ndarray]:
    """Points along the outline (body frame) with their inward unit normals, corners left out."""
    points, normals = [], []
    for a, b in zip(T_OUTLINE, np.roll(T_OUTLINE, -1, axis=0), strict=True):
        edge = b - a
        length = np.linalg.norm(edge)
        tangent = edge / length
        normal = np.array([-tangent[1], tangent[0]])
        midpoint = (a + b) / 2
        # Orient inward: test a point just inside along the normal against the T polygon.
        probe = sg.Point(*(midpoint + 0.5 * normal))
        if not T_POLYGON.contains(probe):
            normal = -normal
        count = max(1, int(length // CONTACT_SPACING))
        for k in range(count):
            s = (k + 0.5) / count
            if s * length < 6 or (1 - s) * length < 6:
                continue
            points.append(a + s * edge)
            normals.append(normal)
    return np.array(points), np.array(normals)


T_POLYGON = sg.Polygon(T_OUTLINE)
GOAL_CORNERS = T_OUTLINE @ _rot(GOAL[2]).T + GOAL[:2]
CONTACTS, NORMALS = _contact_candidates()


def _corners(pose: np.ndarray) -> np.ndarray:
    return T_OUTLINE @ _rot(pose[2]).T + pose[:2]


def pose_error(pose: np.ndarray) -> float:
    """Mean distance (px) of the T's outline corners from where they are at the goal.

    Unlike "position error + weighted angle error" this is small exactly when the overlap with the goal is
    large, whatever mix of offset and turn is left, so the planner optimises what success measures.
    """
    return float(np.linalg.norm(_corners(pose) - GOAL_CORNERS, axis=1).mean())


GOAL_POLYGON = sg.Polygon(GOAL_CORNERS)


def coverage(pose: np.ndarray) -> float:
    """gym-pusht's success measure: area(goal T intersected with block T) / area(T)."""
    return float(GOAL_POLYGON.intersection(sg.Polygon(_corners(pose))).area / GOAL_POLYGON.area)


class Sandbox:
    """A private pymunk world with the same bodies as gym-pusht's, set to any exact state."""

    def __init__(self):
        self._env = PushTEnv(obs_type="state")
        self._env._setup()
        self.space, self.agent, self.block = self._env.space, self._env.agent, self._env.block
        self.dt = self._env.dt
        self.substeps = int(1 / (self._env.dt * self._env.control_hz))
        self.k_p, self.k_v = self._env.k_p, self._env.k_v

    def load(self, src: PushTEnv) -> None:
        self.agent.position, self.agent.velocity = src.agent.position, src.agent.velocity
        # Angle first, then position: sets the exact pose (the legacy order would move the origin).
        self.block.angle = src.block.angle
        self.block.position = src.block.position
        self.block.velocity, self.block.angular_velocity = src.block.velocity, src.block.angular_velocity
        self.space.reindex_shapes_for_body(self.block)

    def step(self, target) -> None:
        target = pymunk.Vec2d(float(target[0]), float(target[1]))
        for _ in range(self.substeps):
            acc = self.k_p * (target - self.agent.position) + self.k_v * (pymunk.Vec2d(0, 0) - self.agent.velocity)
            self.agent.velocity += acc * self.dt
            self.space.step(self.dt)

    def block_pose(self) -> np.ndarray:
        return np.array([*self.block.position, self.block.angle])


def block_pose(env: PushTEnv) -> np.ndarray:
    return np.array([*env.block.position, env.block.angle])


def _path(start: np.ndarray, goal: np.ndarray, step: float) -> list[np.ndarray]:
    dist = np.linalg.norm(goal - start)
    n = max(1, int(np.ceil(dist / step)))
    return [start + (goal - start) * (k + 1) / n for k in range(n)]


class PushtExpert:
    def __init__(self, rng: np.random.Generator, noise_px: float = 1.0, candidates: int = 10):
        self.rng = rng
        self.noise_px = float(noise_px)
        self.candidates = int(candidates)
        self.transit_speed = float(rng.uniform(14.0, 22.0))  # px per 10 Hz step
        self.push_speed = float(rng.uniform(9.0, 14.0))
        self.sandbox = Sandbox()
        self._queue: list[np.ndarray] = []

    # -- geometry in the world frame ----------------------------------------------------------------

    @staticmethod
    def _world_contacts(pose):
        rot = _rot(pose[2])
        return CONTACTS @ rot.T + pose[:2], NORMALS @ rot.T

    @staticmethod
    def _world_polygon(pose, buffer: float):
        rot = _rot(pose[2])
        return sg.Polygon(T_OUTLINE @ rot.T + pose[:2]).buffer(buffer)

    def _approach(self, agent, pose, contact, normal) -> list[np.ndarray] | None:
        pre = contact - normal * (AGENT_RADIUS + 4.0)
        clearance = self._world_polygon(pose, AGENT_RADIUS + 2.0)
        if clearance.contains(sg.Point(*pre)):
            return None  # a concave corner: the disc does not fit in front of this contact
        if not sg.LineString([agent, pre]).intersects(clearance):
            return _path(agent, pre, self.transit_speed)
        # Around the block: out to a circle about its centre of gravity, along it, then in along the normal.
        cog = pose[:2] + _rot(pose[2]) @ np.array([0.0, 45.0])
        a0 = np.arctan2(*(agent - cog)[::-1])
        back = contact - normal * (AGENT_RADIUS + 30.0)
        a1 = np.arctan2(*(back - cog)[::-1])
        radius = max(DETOUR_RADIUS, float(np.linalg.norm(agent - cog)))
        waypoints = [cog + radius * np.array([np.cos(a0), np.sin(a0)])]
        sweep = _wrap(a1 - a0)
        n_arc = max(1, int(np.ceil(abs(sweep) * radius / self.transit_speed)))
        waypoints += [
            cog + DETOUR_RADIUS * np.array([np.cos(a0 + sweep * k / n_arc), np.sin(a0 + sweep * k / n_arc)])
            for k in range(1, n_arc + 1)
        ]
        path = _path(agent, waypoints[0], self.transit_speed)
        for w in waypoints[1:]:
            path.append(w)
        path += _path(path[-1], back, self.transit_speed) + _path(back, pre, self.transit_speed)
        return path

    def _shortlist(self, pose) -> list[int]:
        """Contacts whose quasi-static push agrees with the pose error, plus a few random ones."""
        contacts, normals = self._world_contacts(pose)
        cog = pose[:2] + _rot(pose[2]) @ np.array([0.0, 45.0])
        goal_cog = GOAL[:2] + _rot(GOAL[2]) @ np.array([0.0, 45.0])
        error = np.array([*(goal_cog - cog), GYRATION * _wrap(GOAL[2] - pose[2])])
        arm = contacts - cog
        lever = (arm[:, 0] * normals[:, 1] - arm[:, 1] * normals[:, 0]) / GYRATION  # z of arm x normal
        motion = np.column_stack([normals, lever])
        motion /= np.linalg.norm(motion, axis=1, keepdims=True)
        score = motion @ error
        order = list(np.argsort(-score))
        best = order[: self.candidates]
        extra = self.rng.choice(order[self.candidates :], size=min(3, len(order) - self.candidates), replace=False)
        return [int(i) for i in (*best, *extra)]

    def _plan(self, env: PushTEnv) -> list[np.ndarray]:
        pose = block_pose(env)
        start_error = pose_error(pose)
        push_speed = float(np.clip(0.4 * start_error, 2.0, self.push_speed))
        plan = self._search(env, self._shortlist(pose), push_speed)
        if plan is None:
            # Stuck near the goal (the usual case): no straight push lowers the corner error any more, but
            # the success test is coverage. Retry every contact with slow pushes, also slanted +/-30 deg off
            # the normal (within the friction cone, so the disc does not slide, but with another mix of
            # turn and shift), and score them by coverage directly.
            plan = self._search(
                env, range(len(CONTACTS)), max(0.5, push_speed / 3), slants=(0.0, -0.5, 0.5), by_coverage=True
            )
        if plan is None:
            # Nothing helps from here (rare): back off from the block and look again from there.
            agent = np.array(env.agent.position)
            cog = pose[:2] + _rot(pose[2]) @ np.array([0.0, 45.0])
            away = agent + 25.0 * (agent - cog) / max(np.linalg.norm(agent - cog), 1e-6)
            return _path(agent, np.clip(away, 20, 492), self.transit_speed)
        return plan

    def _search(
        self, env: PushTEnv, candidates, push_speed: float, slants=(0.0,), by_coverage: bool = False
    ) -> list[np.ndarray] | None:
        """Best simulated (contact, direction, push length), or None if none improves on the current pose."""
        pose = block_pose(env)
        agent = np.array(env.agent.position)
        start_error = pose_error(pose)
        start = -coverage(pose) if by_coverage else start_error
        contacts, normals = self._world_contacts(pose)
        best = None
        for i in candidates:
            approach = self._approach(agent, pose, contacts[i], normals[i])
            if approach is None:
                continue
            for slant in slants:
                direction = _rot(slant) @ normals[i]
                self.sandbox.load(env)
                for target in approach:
                    self.sandbox.step(target)
                path = list(approach)
                point = approach[-1]
                for _ in range(int(min(100.0, 1.5 * start_error + 10.0) / push_speed) + 1):
                    point = point + direction * push_speed
                    self.sandbox.step(point)
                    path.append(point)
                    reached = self.sandbox.block_pose()
                    error = pose_error(reached)
                    value = -coverage(reached) if by_coverage else error
                    cost = value + (0.001 if by_coverage else 0.15) * len(path)
                    if best is None or cost < best[0]:
                        best = (cost, value, list(path) + [point - direction * 8.0])
                    if error > start_error + 20:
                        break
        if best is None or best[1] >= start - (0.002 if by_coverage else 0.1):
            return None
        return best[2]

    def act(self, env: PushTEnv) -> np.ndarray:
        """Next absolute target for the raw gym-pusht env `env` (privileged: reads its bodies)."""
        if not self._queue:
            self._queue = self._plan(env)
        target = self._queue.pop(0) + self.rng.normal(0.0, self.noise_px, 2)
        return np.clip(target, 0.0, 512.0).astype(np.float64)
