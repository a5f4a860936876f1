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
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mapcal.errors import ParamsError

__all__ = ["BEHAVIORS", "Behavior", "RecoveryEvent", "RecoveryParams", "behavior_name", "start_behavior"]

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
        Seconds allowed without moving ``oscillation_distance`` before a
        recovery (move_base's default 0 disables it; Nav2's progress checker
        allows 10 s). 20 s here: on the benchmark maps the DWA frees itself
        from slow U-turns round wall tips within 20 s, and a recovery after
        10 s interrupted it there (``benchmarks/nav_success.py``).
    oscillation_distance : float
        Metres the robot must move to count as progress (move_base 0.5).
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
    oscillation_timeout: float = 20.0
    oscillation_distance: float = 0.5
    controller_patience: float = 15.0
    planner_patience: float = 5.0
    spin_dist: float = 1.57
    backup_dist: float = 0.30
    backup_speed: float = 0.05
    wait_duration: float = 5.0

    def __post_init__(self) -> None:
        names = tuple(behavior_name(b) for b in self.recovery_behaviors)
        object.__setattr__(self, "recovery_behaviors", names)
        for name in ("oscillation_timeout", "oscillation_distance", "controller_patience",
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
