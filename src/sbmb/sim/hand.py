"""The simulated person of a bring-up (sbmb.bringup.person's shape): holds, tilts and steadies the
simulated bike as asked, watches its wheels and bars, answers, and types on the phone.

Poses are a person's, not a jig's: a little off (upright 2 deg rolled, tilts of 35-40 deg with a few
degrees about the other axes, the heading wandering). Carried in the hands, the frame is held and the
IMU follows `HandMotion` (the board's `hand_motion`); on the stand the plant moves by itself and the hand
steadies it once it leans past `catch_deg` (upright again, at rest). What it sees comes from the
simulated bike's truth: the drive motor turns the way its terminal voltage says (integrated over what
it watched), the bars stand at the servo's `bars_deg()` and stop at the bike's mechanical travel
([steer_servo] min_angle_deg ... max_angle_deg about the true centre). The answer tolerances are a
careful person's: straight within 0.5 deg, a movement seen from 2 deg.
"""

import math

from sbmb.fusion.quaternion import conjugate, from_euler, from_rotation_vector, multiply, rotate_inverse
from sbmb.fusion.quaternion import to_rotation_vector

DEG = math.pi / 180.0
# pose -> (roll, pitch, yaw) [deg] as the person holds it, and the seconds the move takes
POSES = {"upright": ((2.0, -1.5, 10.0), 1.0), "tilt_right": ((40.0, 3.0, 14.0), 1.5),
         "tilt_forward": ((-2.5, -35.0, 6.0), 1.5)}
SETTLE_S = 0.3  # after reaching a pose, before saying it is there
STRAIGHT_DEG = 0.5
SEEN_DEG = 2.0
END_STOP_MARGIN_DEG = 0.5  # past the travel by this much, the bars bind
CATCH_DEG = {"stand_hold": 3.0, "stand_arm": 6.0}  # the hand, or the stand, stops a lean beyond this
# held still until the wheel starts, then let go gently: nobody lets go exactly upright
RELEASE_LEAN_DEG = 0.5
HELD_S = 1e9
IDLE_US = 20000


class HandMotion:
    """Orientation and body rate of a carried frame: constant-rate turns between held poses.
    at(t_s) -> (gyr (x, y, z) [rad/s], specific force [m/s^2], q body->NED), both body FRD."""

    def __init__(self, t_s, q, g_m_s2):
        self.g_m_s2 = g_m_s2
        self._segments = [(t_s, q, (0.0, 0.0, 0.0))]

    def move(self, t_s, roll_deg, pitch_deg, yaw_deg, move_s):
        """From wherever the frame is at t_s to the pose, in move_s; then held."""
        q0 = self.at(t_s)[2]
        q1 = from_euler(roll_deg * DEG, pitch_deg * DEG, yaw_deg * DEG)
        turn = to_rotation_vector(multiply(conjugate(q0), q1))
        self._segments = [s for s in self._segments if s[0] < t_s]
        self._segments.append((t_s, q0, tuple(r / move_s for r in turn)))
        self._segments.append((t_s + move_s, q1, (0.0, 0.0, 0.0)))

    def at(self, t_s):
        t0, q0, rate = self._segments[0]
        for segment in self._segments:
            if segment[0] <= t_s:
                t0, q0, rate = segment
        dt = t_s - t0
        q = multiply(q0, from_rotation_vector(rate[0] * dt, rate[1] * dt, rate[2] * dt))
        return rate, rotate_inverse(q, (0.0, 0.0, -self.g_m_s2)), q


class SimulatedHand:
    """A person at the simulated bike. `attach(board)` after each (re)opening; `phone(data)` writes on
    the RC link's other end; `consent` is `yes`, or else asked of `fallback` (the terminal's person)."""

    def __init__(self, params, yes=False, fallback=None, phone=None, out=None):
        self.params = params
        self.yes = yes
        self.fallback = fallback
        self.phone = phone
        self.out = out or (lambda text: None)
        s = params.steer_servo
        self.travel_deg = (s.min_angle_deg - s.centre_angle_deg, s.max_angle_deg - s.centre_angle_deg)
        self.board = None
        self.idle = None
        self.catch_deg = None
        self._release_on_wheel = False
        self._drive_v_s = 0.0
        self._bars_seen = 0.0
        self.log = []  # (what, detail) of everything it did and said, for the reader of a test

    def attach(self, board, clock=None):
        """The simulated bike to hold and watch; `clock`: the one the world runs on when another board's
        clock drives it (the firmware's in simavr), else its own."""
        self.board = board
        self.clock = clock if clock is not None else board.clock
        self.catch_deg = None
        self._release_on_wheel = False
        board.clock.add_listener(self._watch)
        self._bars_seen = board.steer_servo.bars_deg()

    # --- what it notices while time passes -------------------------------------------------------
    def _watch(self, t0_us, t1_us):
        board = self.board
        self._drive_v_s += board.drive_driver.applied_voltage_v * (t1_us - t0_us) * 1e-6
        plant = board.plant
        if self._release_on_wheel and board.wheel_motor.pwm != 0:  # the wheel started: let go
            self._release_on_wheel = False
            plant.held = False
            board.hold_until_s = plant.t_s
        if (self.catch_deg is not None and board.hand_motion is None
            and abs(plant.x[0]) > self.catch_deg * DEG):
            plant.x = (0.0, 0.0) + tuple(plant.x[2:])  # steadied upright again

    def _wait(self, seconds):
        """Time passes while the person acts; `idle()` (set by whoever keeps a board alive) every 20 ms."""
        clock = self.clock
        end = clock.now_us() + int(seconds * 1e6)
        while clock.now_us() < end:
            clock.sleep_until_us(min(end, clock.now_us() + IDLE_US))
            if self.idle is not None:
                self.idle()

    # --- the person's shape ----------------------------------------------------------------------
    def say(self, text):
        self.out(text)

    def consent(self, text):
        self.log.append(("consent", text))
        if self.yes:
            return True
        return self.fallback is not None and self.fallback.consent(text)

    def do(self, action, text):
        self.log.append(("do", action))
        board = self.board
        plant = board.plant
        if action in POSES:
            if board.hand_motion is None:  # picked up from the stand, as it stands
                plant.held = True
                board.hold_until_s = HELD_S
                q = board.plant.imu_motion(self.params.imu.height_m)[2]
                board.hand_motion = HandMotion(plant.t_s, q, self.params.bike.g_m_s2)
            (roll, pitch, yaw), move_s = POSES[action]
            board.hand_motion.move(plant.t_s, roll, pitch, yaw, move_s)
            self._wait(move_s + SETTLE_S)
        elif action in ("roll_right_and_back", "pitch_forward_and_back"):
            motion = board.hand_motion
            roll, pitch, yaw = POSES["upright"][0]
            t = plant.t_s + 0.3
            if action == "roll_right_and_back":
                motion.move(t, roll + 30.0, pitch, yaw, 1.0)
            else:
                motion.move(t, roll, pitch - 30.0, yaw, 1.0)
            motion.move(t + 1.5, roll, pitch, yaw, 1.0)  # and back; the step records meanwhile
        elif action in ("stand_hold", "stand_arm", "on_ground", "lift_rear"):
            board.hand_motion = None  # set down on the stand (or the ground) upright, at rest
            lean = RELEASE_LEAN_DEG * DEG if action == "stand_arm" else 0.0  # nobody lets go exactly upright
            plant.x = (lean, 0.0) + tuple(plant.x[2:])
            plant.held = action != "stand_hold"  # held loosely: the frame rocks; else held still
            board.hold_until_s = plant.t_s if action == "stand_hold" else HELD_S
            self.catch_deg = CATCH_DEG.get(action)
            self._release_on_wheel = action == "stand_arm"
            self._drive_v_s = 0.0
            self._wait(0.2)
        elif action == "watch_bars":
            self._bars_seen = board.steer_servo.bars_deg()
        elif action == "rc_send":
            self.phone(b"S")
        else:
            raise ValueError("the simulated hand cannot %r" % action)

    def ask(self, question, text, choices):
        servo = self.board.steer_servo
        if question == "drive_turned":
            turned, self._drive_v_s = self._drive_v_s, 0.0
            answer = "f" if turned > 0.01 else "b" if turned < -0.01 else "n"
        elif question == "steer_moved":
            bars = servo.bars_deg()
            moved, self._bars_seen = bars - self._bars_seen, bars
            answer = "r" if moved >= SEEN_DEG else "l" if moved <= -SEEN_DEG else "n"
        elif question == "steer_straight":
            bars = servo.bars_deg()
            self._bars_seen = bars
            answer = "s" if abs(bars) <= STRAIGHT_DEG else "r" if bars > 0 else "l"
        elif question == "steer_free":
            bars = servo.bars_deg()
            self._bars_seen = bars
            low, high = self.travel_deg
            answer = "y" if low - END_STOP_MARGIN_DEG <= bars <= high + END_STOP_MARGIN_DEG else "n"
        else:
            raise ValueError("the simulated hand cannot answer %r" % question)
        self.log.append(("ask", question, answer))
        return answer
