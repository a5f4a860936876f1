"""Recovery behaviours of the simulated robot, as move_base and Nav2 run them.

When the robot stops making progress (it has not moved ``oscillation_distance``
within ``oscillation_timeout``), when the local planner finds no valid command
for ``controller_patience`` seconds, or when no global plan can be made from
the current pose for ``planner_patience`` seconds, the simulation runs the next
behaviour of ``recovery_behaviors`` and then replans from the current pose
(move_base's CLEARING state followed by PLANNING). The behaviours are taken
round-robin, as in Nav2's recovery subtree; progress resets the sequence to
its first behaviour, and after ``number_of_retries`` recoveries without
progress the run is aborted (Nav2's RecoveryNode; move_base aborts after one
pass through its list, which is ``number_of_retries = len(recovery_behaviors)``).

Behaviours (Nav2 behaviour names; move_base's recovery types map onto them):

``clear_costmap``
    Nav2 ClearEntireCostmap / move_base ClearCostmapRecovery. The simulated
    costmap is the static map (no sensor layers to clear), so this resets the
    local planner's memory (oscillation locks, plan progress) and replans.
``spin``
    Nav2 Spin / move_base RotateRecovery: turn in place by ``spin_dist`` (rad),
    towards the new plan's direction, within the DWA's rotation limits.
``backup``
    Nav2 BackUp: drive straight back ``backup_dist`` (m) at ``backup_speed``
    (m/s), stopping before the robot would enter an inscribed or lethal cell.
``wait``
    Nav2 Wait: stand still for ``wait_duration`` seconds (useful with moving
    obstacles; in the static simulation it only lets time pass).

Progress is Nav2's progress checker (``movement_time_allowance`` 10 s,
``required_movement_radius`` 0.5 m, read into move_base's names
``oscillation_timeout`` / ``oscillation_distance``); it restarts after every
recovery, so a behaviour's own turning or backing up is not progress.

A place the robot cannot get past: when a recovery starts within
``oscillation_distance`` of where the previous one started, the replan after
it closes the narrowest passage of the plan ahead (:func:`blocked_passage`,
only when it is narrow: a passage one or two cells wider than the robot's
inscribed circle, which a global planner takes but no DWA arc may follow, as
the one-cell channel of unknown cells between inscribed ones on intel_lab) and
the robot takes another way; when no other way exists the passage opens again.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mapcal.errors import ParamsError
from mapcal.gridmap import cell_to_map

if TYPE_CHECKING:
    from mapcal.nav.costmap import Costmap

__all__ = ["BEHAVIORS", "Behavior", "RecoveryEvent", "RecoveryParams", "behavior_name", "blocked_passage",
           "start_behavior"]

#: Behaviour names accepted in ``recovery_behaviors``.
BEHAVIORS = ("clear_costmap", "spin", "backup", "wait")

#: move_base recovery types / names and Nav2 BT node names -> behaviour.
_ALIASES = {
    "clear_costmap_recovery/clearcostmaprecovery": "clear_costmap",
    "clearcostmaprecovery": "clear_costmap", "conservative_reset": "clear_costmap",
    "aggressive_reset": "clear_costmap", "clearentirecostmap": "clear_costmap",
    "rotate_recovery/rotaterecovery": "spin", "rotaterecovery": "spin",
    "rotate_recovery": "spin", "moveslowandclear": "clear_costmap",
    "move_slow_and_clear/moveslowandclear": "clear_costmap", "back_up": "backup",
}


def behavior_name(value: object) -> str:
    """The behaviour a ``recovery_behaviors`` entry names.

    Parameters
    ----------
    value : str or dict
        A Nav2 behaviour name (``spin``, ``backup``, ``wait``, ``clear_costmap``),
        or a move_base entry ``{name: ..., type: ...}`` (the type decides, e.g.
        ``rotate_recovery/RotateRecovery``).

    Raises
    ------
    ParamsError
        For anything else.
    """
    text = value.get("type", value.get("name")) if isinstance(value, dict) else value
    key = str(text).strip().lower() if isinstance(text, str) else ""
    name = _ALIASES.get(key, key)
    if name not in BEHAVIORS:
        raise ParamsError(f"recovery behaviour {value!r} is not one of {', '.join(BEHAVIORS)} "
                          "(or move_base's clear_costmap_recovery / rotate_recovery types)")
    return name


@dataclass(frozen=True)
class RecoveryParams:
    """Progress checking and recovery parameters (move_base names; Nav2 behaviour defaults).

    Attributes
    ----------
    recovery_behaviors : tuple of str
        Behaviours in the order they are tried (:data:`BEHAVIORS`); default
        Nav2's recovery sequence without ``wait`` (which cannot help in the static
        simulation): clear_costmap, spin, backup.
    recovery_behavior_enabled : bool
        move_base's switch; False aborts at the first trigger.
    number_of_retries : int
        Recoveries in a row without progress before the run is aborted
        (Nav2's navigate_to_pose RecoveryNode: 6).
    oscillation_timeout : float
        Seconds allowed without progress before a recovery: Nav2's progress
        checker ``movement_time_allowance`` (10 s; read from Nav2 files under that
        name). move_base's own default 0 switches the check off (a stalled robot
        then stands until the run times out); set it so to reproduce move_base.
    oscillation_distance : float
        Metres the robot must move to count as progress (move_base
        ``oscillation_distance`` and Nav2 ``required_movement_radius``, both 0.5).
    required_movement_angle : float
        Radians of turning that also count as progress (Nav2's PoseProgressChecker
        uses 0.5); 0, the default, counts distance only, as Nav2's default
        SimpleProgressChecker and move_base do (a robot turning back and forth
        in front of a wall would otherwise count as progressing).
    controller_patience : float
        Seconds without a valid local-planner command before a recovery (move_base 15).
    planner_patience : float
        Seconds without a valid global plan from the current pose before a recovery (move_base 5).
    spin_dist : float
        Radians turned by ``spin`` (Nav2 1.57).
    backup_dist : float
        Metres driven back by ``backup`` (Nav2 0.30).
    backup_speed : float
        m/s of ``backup`` (Nav2 0.05).
    wait_duration : float
        Seconds of ``wait`` (Nav2 BT 5).
    """

    recovery_behaviors: tuple[str, ...] = ("clear_costmap", "spin", "backup")
    recovery_behavior_enabled: bool = True
    number_of_retries: int = 6
    oscillation_timeout: float = 10.0
    oscillation_distance: float = 0.5
    required_movement_angle: float = 0.0
    controller_patience: float = 15.0
    planner_patience: float = 5.0
    spin_dist: float = 1.57
    backup_dist: float = 0.30
    backup_speed: float = 0.05
    wait_duration: float = 5.0

    def __post_init__(self) -> None:
        names = tuple(behavior_name(b) for b in self.recovery_behaviors)
        object.__setattr__(self, "recovery_behaviors", names)
        for name in ("oscillation_timeout", "oscillation_distance", "required_movement_angle",
                     "controller_patience",
                     "planner_patience", "spin_dist", "backup_dist", "backup_speed", "wait_duration"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) \
                    or not math.isfinite(value) or value < 0:
                raise ParamsError(f"recovery parameter {name!r} must be a finite number >= 0, "
                                  f"got {value!r}")
        if not isinstance(self.number_of_retries, int) or isinstance(self.number_of_retries, bool) \
                or self.number_of_retries < 0:
            raise ParamsError("recovery parameter 'number_of_retries' must be an integer >= 0, "
                              f"got {self.number_of_retries!r}")
        if self.recovery_behavior_enabled and self.number_of_retries and not self.recovery_behaviors:
            raise ParamsError("recovery parameter 'recovery_behaviors' is empty; list at least one "
                              f"of {', '.join(BEHAVIORS)} or set recovery_behavior_enabled: false")
        if self.backup_dist > 0 and self.backup_speed <= 0:
            raise ParamsError("recovery parameter 'backup_speed' must be > 0 when backup_dist > 0")


@dataclass(frozen=True)
class RecoveryEvent:
    """One recovery the simulated robot ran.

    Attributes
    ----------
    time_s : float
        Simulated time it started, s.
    behavior : str
        One of :data:`BEHAVIORS`.
    trigger : str
        ``"oscillation"`` (no progress), ``"controller"`` (no valid command) or
        ``"planner"`` (no plan from the current pose).
    x, y : float
        Where it started, map frame (m).
    """

    time_s: float
    behavior: str
    trigger: str
    x: float
    y: float

    def to_json_dict(self) -> dict[str, object]:
        """``{"t", "behavior", "trigger", "x", "y"}`` for ``mapcal route --json``."""
        return {"t": round(self.time_s, 3), "behavior": self.behavior, "trigger": self.trigger,
                "x": round(self.x, 4), "y": round(self.y, 4)}


#: ``legal(points (N, 2)) -> bool (N,)``: positions the robot's centre may occupy.
LegalFn = Callable[[np.ndarray], np.ndarray]


class Behavior:
    """A running recovery: ``step`` gives (v, w, finished) per control period.

    Parameters
    ----------
    name : str
    params : RecoveryParams
    dt : float
        Control period, s.
    max_w, acc_w : float
        Rotation speed (rad/s) and acceleration (rad/s^2) limits.
    acc_v : float
        Translational acceleration limit, m/s^2.
    turn_sign : float
        +1 / -1: the spin direction.
    legal : callable
        Legality of robot centre positions (for ``backup``).
    """

    def __init__(self, name: str, params: RecoveryParams, dt: float, max_w: float, acc_w: float,
                 acc_v: float, turn_sign: float, legal: LegalFn) -> None:
        self.name, self.p, self.dt = name, params, dt
        self.max_w, self.acc_w, self.acc_v = max_w, acc_w, acc_v
        self.sign = 1.0 if turn_sign >= 0 else -1.0
        self.legal = legal
        self.turned = 0.0
        self.driven = 0.0
        self.elapsed = 0.0

    def step(self, pose: np.ndarray, vel: tuple[float, float]) -> tuple[float, float, bool]:
        """Command for the next control period and whether the behaviour has finished.

        Parameters
        ----------
        pose : (x, y, yaw)
        vel : (v, w)
            Current velocity.
        """
        self.elapsed += self.dt
        v_now, w_now = vel
        if abs(v_now) > 1e-3 and self.name != "backup":  # brake first
            return math.copysign(max(0.0, abs(v_now) - self.acc_v * self.dt), v_now), 0.0, False
        if self.name == "clear_costmap":
            return 0.0, 0.0, True
        if self.name == "wait":
            return 0.0, 0.0, self.elapsed >= self.p.wait_duration
        if self.name == "spin":
            left = self.p.spin_dist - self.turned
            if left <= 1e-3:
                return 0.0, 0.0, abs(w_now) < 1e-3
            w = min(self.max_w, abs(w_now) + self.acc_w * self.dt, math.sqrt(2.0 * self.acc_w * left))
            w = max(w, min(0.4, left / self.dt))
            w = min(w, left / self.dt)
            self.turned += w * self.dt
            return 0.0, self.sign * w, False
        # backup: straight back while the cell behind stays legal
        left = self.p.backup_dist - self.driven
        if left <= 1e-3:
            return 0.0, 0.0, True
        v = min(self.p.backup_speed, left / self.dt)
        ahead = pose[:2] - (v * self.dt + 0.02) * np.array([math.cos(pose[2]), math.sin(pose[2])])
        if not bool(self.legal(ahead[None, :])[0]):
            return 0.0, 0.0, True  # would collide: stop the back-up here
        self.driven += v * self.dt
        return -v, 0.0, False


def start_behavior(name: str, params: RecoveryParams, dt: float, max_w: float, acc_w: float,
                   acc_v: float, turn_sign: float, legal: LegalFn) -> Behavior:
    """A new :class:`Behavior` (see its parameters)."""
    return Behavior(name, params, dt, max_w, acc_w, acc_v, turn_sign, legal)


#: A passage counts as narrow when it leaves the robot's inscribed circle at most this much
#: room on either side, m: two cells at 0.05 m, where no DWA arc but the exact centre line fits
#: (``benchmarks/nav_success.py``: doors 1-3 cells wider than the robot).
NARROW_PASSAGE_SLACK = 0.1
#: How far along the plan ahead of the robot a blocking passage is looked for, m
#: (half the default 3 m local costmap).
BLOCKED_LOOKAHEAD = 1.5


def blocked_passage(path: np.ndarray, path_s: np.ndarray, progress: int, pose: np.ndarray,
                    costmap: Costmap) -> tuple[np.ndarray, tuple[float, float]] | None:
    """The narrow passage ahead that the robot failed to pass, as cells to keep out of.

    Called when recoveries in a row have not restored progress: the narrowest
    point of the plan within :data:`BLOCKED_LOOKAHEAD` metres ahead of the
    robot's progress point, when it is narrow (clearance to the nearest lethal
    cell at most the inscribed radius plus :data:`NARROW_PASSAGE_SLACK`), is
    closed by a disc reaching the obstacles on both sides (radius: its
    clearance plus one cell). The robot's own surroundings (its radius plus a
    cell) stay open. The replan then avoids the passage as if an obstacle
    layer had marked it.

    Parameters
    ----------
    path : ndarray of shape (K, 2)
        The current (densified) plan, map frame (m).
    path_s : ndarray of shape (K,)
        Its arc length, m.
    progress : int
        Index of the plan point the robot has reached.
    pose : (x, y, yaw)
        The robot, map frame.
    costmap : Costmap

    Returns
    -------
    (mask, (x, y)) or None
        Cells to close (bool, the costmap's shape) and the passage's centre (m);
        None when no narrow passage lies ahead.
    """
    h, w = costmap.shape
    s0 = float(path_s[min(progress, len(path_s) - 1)])
    idx = np.flatnonzero((path_s >= s0) & (path_s <= s0 + BLOCKED_LOOKAHEAD))
    if len(idx) == 0:
        return None
    rc = costmap.cell_of(path[idx])
    inside = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
    rc = rc[inside]
    if len(rc) == 0:
        return None
    d = costmap.distance[rc[:, 0], rc[:, 1]].astype(float)
    k = int(np.argmin(d))
    res = costmap.resolution
    if not math.isfinite(d[k]) or d[k] * res > costmap.params.inscribed_radius + NARROW_PASSAGE_SLACK:
        return None
    radius = d[k] + 1.0
    r = int(math.ceil(radius))
    (row, col) = (int(rc[k, 0]), int(rc[k, 1]))
    rows = np.arange(max(0, row - r), min(h, row + r + 1))
    cols = np.arange(max(0, col - r), min(w, col + r + 1))
    rr, cc = np.meshgrid(rows, cols, indexing="ij")
    disc = np.hypot(rr - row, cc - col) <= radius
    # keep the robot's own surroundings open (it must be able to leave)
    robot = costmap.cell_of(np.asarray(pose[:2], dtype=float))
    keep = costmap.params.collision_radius / res + 1.0
    disc &= np.hypot(rr - robot[0], cc - robot[1]) > keep
    if not disc.any():
        return None
    mask = np.zeros((h, w), dtype=bool)
    mask[rr[disc], cc[disc]] = True
    x, y = (float(v) for v in cell_to_map(np.array([row, col]), res, costmap.origin))
    return mask, (x, y)
