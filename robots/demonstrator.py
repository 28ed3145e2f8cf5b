"""A model of a naive human demonstrator who teleoperates the cup (paper 002 Sec. IV-A).

The demonstrator decides, every control cycle, where it wants the cup: a target position of
the cup's bottom centre [m] and a target direction of its axis (as a game controller moves a
virtual hand). A tracking controller (built by the runner with cbmc's core) makes the arm
follow. It sees only what a person would: whether liquid is leaving the cup (with a reaction
delay), a noisy impression of how much has left, and whether the cup is on the table. It
knows nothing of learners; what it pours or spills comes from the physics.

Its plan: lift (clear of the target), carry the cup along a wavy path to its personal spot
above and behind the maker, tilt at its personal rate, slowing down a little before the tilt
at which it expects the liquid (a person sees how full the cup is: the level surface's onset
for that fill, misjudged by a few degrees), until it perceives liquid leaving, hold (tilting
a little further if the flow stops) until it believes about 54.75 ml have left (or the
volume it is asked for), tilt back, carry the cup back and set it down. Over a glass it aims
the cup's lip, not its bottom, and keeps the lip over the glass as it tilts. Asked for
several drinks in a row (paper 004's four 100 ml drinks), it tilts back upright after each,
waits a moment over the glass and pours the next, judging the onset anew for what it
believes is left in the cup.
"""

from __future__ import annotations

import bisect
import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from cbmc.robots.pouring_task import TARGET_ML

TILT_BACK_RAD_S = 2.5  # people jerk the cup back once enough has come out
SLOW_BEFORE_RAD = math.radians(12.0)  # how far before the expected onset they slow down
ONSET_MISJUDGED_RAD = math.radians(4.0)  # the spread of where they expect it (1 sigma)
TRICKLE_ML_S = 10.0  # a flow they see slower than this [ml/s] makes them tilt on
DEFAULT_ONSET_RAD = math.radians(70.0)  # where they expect the liquid unless told
LIP_SHORT_M = 0.01  # how far short of the target's centre a person aiming the lip holds it
CLEARANCE_M = 0.05  # how far above the target's top they lift the cup before carrying it
PAUSE_S = 1.0  # how long they wait upright over the glass between two drinks


@dataclass(frozen=True)
class Style:
    """How one participant pours (all in SI units)."""

    name: str
    speed_m_s: float  # carrying speed
    height_m: float  # cup bottom above the maker's top while pouring
    behind_m: float  # cup bottom behind the maker's centre (-x) while pouring
    tilt_rate_rad_s: float  # how fast the cup is tilted down
    reaction_s: float  # delay from liquid leaving to noticing it
    volume_bias: float  # multiplicative error of the volume impression (0 = exact)
    path_noise_m: float  # amplitude of the waviness of the carrying path
    trial_noise: float  # relative trial-to-trial variation of the above

    def trial(self, rng: np.random.Generator) -> Style:
        """This participant in one trial: every quantity varies by ``trial_noise``."""

        def vary(value: float) -> float:
            return float(value * (1.0 + self.trial_noise * rng.normal()))

        return Style(
            self.name,
            vary(self.speed_m_s),
            vary(self.height_m),
            vary(self.behind_m),
            vary(self.tilt_rate_rad_s),
            max(0.05, vary(self.reaction_s)),
            self.volume_bias + 0.15 * rng.normal(),
            self.path_noise_m,
            0.0,
        )


PARTICIPANTS = (
    Style("p1-careful", 0.15, 0.09, 0.12, 0.45, 0.20, 0.00, 0.004, 0.10),
    Style("p2-quick", 0.30, 0.11, 0.11, 0.65, 0.25, -0.10, 0.008, 0.12),
    Style("p3-high", 0.22, 0.13, 0.12, 0.55, 0.30, 0.10, 0.006, 0.12),
    Style("p4-steady", 0.20, 0.10, 0.13, 0.60, 0.18, 0.05, 0.003, 0.08),
    Style("p5-hasty", 0.35, 0.12, 0.10, 0.80, 0.30, -0.15, 0.012, 0.15),
    Style("p6-slow", 0.12, 0.10, 0.12, 0.35, 0.28, 0.15, 0.004, 0.10),
)


class Step(enum.Enum):
    LIFT = "lift"
    CARRY = "carry"
    TILT = "tilt"
    HOLD = "hold"
    TILT_BACK = "tilt-back"
    PAUSE = "pause"
    RETURN = "return"
    SET_DOWN = "set-down"
    DONE = "done"


@dataclass
class Perception:
    """What the demonstrator is told each cycle."""

    time_s: float
    cup_pos: np.ndarray  # bottom centre [m]
    left_cup: int  # particles that have left the cup so far (not only landed)
    cup_supported: bool


class NaiveDemonstrator:
    """One trial of one participant: ``target(perception) -> (position, axis)`` per cycle."""

    def __init__(
        self,
        style: Style,
        start_pos: np.ndarray,
        maker_pos: np.ndarray,
        particle_ml: float,
        rng: np.random.Generator,
        dt: float = 0.001,
        onset_rad: float | Callable[[float], float] = DEFAULT_ONSET_RAD,
        goals_ml: Sequence[float] = (TARGET_ML,),
        further_m: float = 0.0,
        target_radius_m: float = 0.1,
        lower_m: float = 0.0,
        lip_m: tuple[float, float] | None = None,
    ) -> None:
        """``onset_rad``: the tilt at which the liquid's level surface reaches the lip, what
        the person judges (with ``ONSET_MISJUDGED_RAD``) from the fill they see; or a function
        of the volume [ml] they believe has left, for several drinks. ``goals_ml``: the
        volume of each drink, poured in a row. ``further_m``: how much further behind the
        target than with paper 002's cup they hold the cup's bottom (a taller cup's lip
        reaches further when tilted) [m]. ``target_radius_m``: the size of what they pour
        onto or into; they aim sideways within a tenth of it (1 sigma) [m]. ``lower_m``: how
        much lower than their habit they hold it (close to a glass's rim) [m]. ``lip_m``:
        (height, lip radius) of the cup [m] for a person who aims its lip, not their habit:
        the cup's bottom so far behind the target that the lip is over it, ``LIP_SHORT_M``
        short of its centre, at the tilt where they expect the liquid, and kept there as
        they tilt further (over a glass)."""
        self.style = style.trial(rng)
        self.rng = rng
        self.dt = dt
        self.start = np.asarray(start_pos, dtype=float)
        self._target = np.asarray(maker_pos, dtype=float)
        self._further, self._lip = further_m, lip_m
        self._above = self.style.height_m - lower_m
        self._aside = 0.1 * target_radius_m * rng.normal()
        # lift clear of the target first (a glass stands higher than the cup's bottom)
        self.lift_to = self.start + [0.0, 0.0, 0.08]
        self.lift_to[2] = max(self.lift_to[2], float(maker_pos[2]) + CLEARANCE_M)
        self.particle_ml = particle_ml
        if not goals_ml or min(goals_ml) <= 0.0:
            raise ValueError(f"goals_ml must be positive volumes, got {list(goals_ml)}")
        self.goals_ml = tuple(float(g) for g in goals_ml)
        self.goal_ml = sum(self.goals_ml)
        self.drink = 0  # the drink being poured (index into goals_ml)
        self.drink_starts_s: list[float] = []  # when each drink's tilt began [s]
        self._drink_base_ml = 0.0  # what they believed had left when this drink began
        self._onset = onset_rad if callable(onset_rad) else (lambda _left_ml: onset_rad)
        self.step = Step.LIFT
        self.position = self.start.copy()
        self.angle = 0.0  # tilt about world y [rad]
        self._t_step = 0.0
        self._left_seen_at: float | None = None  # when leaving was first noticed
        self._left_history: list[tuple[float, int]] = []
        self._seen = 0  # particles noticed leaving so far
        self._flow_window: list[tuple[float, int]] = []
        self._phase = rng.uniform(0, 2 * math.pi, 3)
        self._misjudged = ONSET_MISJUDGED_RAD * float(rng.normal())
        self.expected_onset_rad = self._onset(0.0) + self._misjudged
        self.spot = self._spot()
        self.believed_ml = 0.0
        self._now_s = 0.0

    def _spot(self) -> np.ndarray:
        """Where they hold the cup's bottom while pouring [m]."""
        if self._lip is None:
            behind = self.style.behind_m + self._further
        else:  # the lip over the target at the tilt where they expect the liquid, or beyond
            height, radius = self._lip
            theta = min(max(self.expected_onset_rad, self.angle, 0.0), math.pi)
            behind = height * math.sin(theta) + radius * math.cos(theta) + LIP_SHORT_M
        return self._target + [-behind, self._aside, self._above]

    @property
    def axis(self) -> np.ndarray:
        return np.array([math.sin(self.angle), 0.0, math.cos(self.angle)])

    def _move_towards(self, goal: np.ndarray, speed: float) -> bool:
        delta = goal - self.position
        dist = float(np.linalg.norm(delta))
        step = speed * self.dt
        if dist <= step:
            self.position = goal.copy()
            return True
        self.position = self.position + delta / dist * step
        return False

    def _perceived_left(self, p: Perception) -> int:
        """Particles the person has noticed leaving: what left ``reaction_s`` ago."""
        self._left_history.append((p.time_s, p.left_cup))
        horizon = p.time_s - self.style.reaction_s
        while self._left_history and self._left_history[0][0] <= horizon:
            self._seen = self._left_history.pop(0)[1]
        return self._seen

    def target(self, p: Perception) -> tuple[np.ndarray, np.ndarray]:
        """Where the cup should be this cycle: bottom-centre position [m], axis (unit)."""
        s = self.style
        self._t_step += self.dt
        self._now_s = p.time_s
        seen = self._perceived_left(p)
        self.believed_ml = seen * self.particle_ml * (1.0 + s.volume_bias)
        if self.step is Step.LIFT:
            if self._move_towards(self.lift_to, 0.5 * s.speed_m_s):
                self._next(Step.CARRY)
        elif self.step is Step.CARRY:
            wobble = s.path_noise_m * np.sin(2 * math.pi * 0.7 * self._t_step + self._phase)
            if self._move_towards(self.spot, s.speed_m_s) and self._t_step > 0.3:
                self._next(Step.TILT)
            self.position = self.position + wobble * self.dt * 5.0
        elif self.step is Step.TILT:
            # quick until a little before where they expect the liquid, then carefully
            careful = self.angle >= self.expected_onset_rad - SLOW_BEFORE_RAD
            rate = 0.25 * s.tilt_rate_rad_s if careful else s.tilt_rate_rad_s
            self.angle = min(self.angle + rate * self.dt, math.radians(150))
            if seen > 0:
                self._next(Step.HOLD)
        elif self.step is Step.HOLD:
            trickle = self._seen_rate_ml_s(p.time_s, seen, 1.0) < TRICKLE_ML_S
            if trickle and self._t_step > 1.0:  # the flow stopped or trickles: tilt a little more
                self.angle = min(self.angle + 0.3 * s.tilt_rate_rad_s * self.dt, math.radians(150))
            drink_ml = self.believed_ml - self._drink_base_ml
            if drink_ml + self._expected_more_ml(p.time_s, seen) >= self.goals_ml[self.drink]:
                self._next(Step.TILT_BACK)
        elif self.step is Step.TILT_BACK:
            self.angle = max(0.0, self.angle - TILT_BACK_RAD_S * self.dt)
            if self.angle == 0.0:
                more = self.drink + 1 < len(self.goals_ml)
                self._next(Step.PAUSE if more else Step.RETURN)
        elif self.step is Step.PAUSE:  # upright over the glass: the next drink
            if self._t_step < self.dt:  # they judge the onset anew and where to hold the cup
                self.expected_onset_rad = self._onset(self.believed_ml) + self._misjudged
                self.spot = self._spot()
            at_spot = self._move_towards(self.spot, 0.5 * s.speed_m_s)
            if self._t_step >= PAUSE_S and at_spot:
                self.drink += 1
                self._drink_base_ml = self.believed_ml
                self._next(Step.TILT)
        elif self.step is Step.RETURN:
            if self._move_towards(self.start + [0.0, 0.0, 0.06], s.speed_m_s):
                self._next(Step.SET_DOWN)
        elif self.step is Step.SET_DOWN:
            self._move_towards(self.start + [0.0, 0.0, -0.002], 0.05)
            if p.cup_supported and self._t_step > 0.5:
                self._next(Step.DONE)
        if self._lip is not None and self.step in (Step.TILT, Step.HOLD, Step.TILT_BACK):
            self.position[0] = self._spot()[0]  # the lip stays over the target
        return self.position.copy(), self.axis

    def _expected_more_ml(self, now_s: float, seen: int) -> float:
        """What the person expects still to come out while they react: the flow they see
        (over the last 0.2 s) times their reaction time."""
        return self._seen_rate_ml_s(now_s, seen, 0.2) * self.style.reaction_s

    def _seen_rate_ml_s(self, now_s: float, seen: int, window_s: float) -> float:
        """The flow the person sees [ml/s], over the last ``window_s`` (their impression:
        with their volume bias)."""
        self._flow_window.append((now_s, seen))
        while self._flow_window and self._flow_window[0][0] < now_s - 1.0:
            self._flow_window.pop(0)
        first = bisect.bisect_left(self._flow_window, now_s - window_s, key=lambda x: x[0])
        (t0, n0), (t1, n1) = self._flow_window[first], self._flow_window[-1]
        if t1 <= t0:
            return 0.0
        return (n1 - n0) / (t1 - t0) * self.particle_ml * (1.0 + self.style.volume_bias)

    def _next(self, step: Step) -> None:
        self.step = step
        self._t_step = 0.0
        if step is Step.TILT:
            self.drink_starts_s.append(self._now_s)

    @property
    def done(self) -> bool:
        return self.step is Step.DONE

    def believes_failed(self, spilled_seen: bool) -> bool:
        """Would this person repeat the trial? If they saw liquid miss the maker, or their
        impression of the poured volume is off by more than half the goal."""
        return spilled_seen or abs(self.believed_ml - self.goal_ml) > 0.5 * self.goal_ml
