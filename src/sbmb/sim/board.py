"""The simulated board: plant physics, actuators, sensor models and a virtual clock behind the board
contract (docs/architecture.md).

The board is the truth: it is built from the simulated bike's configuration, which need not be what the
controller believes. Sleeping on `clock` advances the plant: the interval is split at scripted events
and at the drivers' scheduled output changes and, when a driver's or the supply's output depends on the
current, into physics steps of at most `plant.max_dt_s`; the supply ([battery], sim.battery) and the
motor drivers ([actuator], sim.actuators) are evaluated from the plant's present state at a piece's
start where a driver's change is due (or they depend on the current, or a loop period has passed) and
held meanwhile (the plant sub-steps by itself within `advance`).
Time passes as [timing] says (sim.timing): `imu.read()` returns the chip's latest sample, the truth of
its DLPF delay earlier (remembered at its instant by dense output), and spends the bus time, through
which the plant waits (`catch_up()` brings it to the clock); the first PWM write after a read spends the
compute time; the command reaches the pins after the link's delay and the driver's own (PWM period,
dead time).
Scripted events: the frame held still by hand until `hold_until_s`; pushes (external torque pulses).
"""

import collections
import math

from sbmb.control.plant_constants import PlantConstants
from sbmb.control.steer_servo import SteerServo
from sbmb.core.clock import VirtualClock
from sbmb.core.messages import ACC_CLIPPED, GYR_CLIPPED
from sbmb.hal.saturation import SaturationWatch
from sbmb.hal.wheel_pulses import PulseSpeed
from sbmb.sim.actuators import motor_drivers
from sbmb.sim.battery import make_supply
from sbmb.sim.imu_model import ImuErrorModel
from sbmb.sim.kinematics import field_in_body
from sbmb.sim.plant import Plant
from sbmb.sim.riding_plant import RidingPlant
from sbmb.sim.timing import Timing

ENCODER_COUNTS_PER_REV = 1440  # quadrature counts per wheel revolution of the optional encoder
_GYR_AND_Q, _ACC = (1, 3), (2,)  # parts of a remembered motion (t, gyr, acc, q)


class SimImu:
    """The MPU-9250 error model reading the plant (ImuSample in body FRD, SI): the mean of the chip's
    samples since the last read (its FIFO, as sbmb.hal.mpu9250 reads it), each its DLPF delay old; the
    read spends the bus time."""

    def __init__(self, board, model):
        self.board = board
        self.model = model
        self.counters = {}
        self.saturation = SaturationWatch("simulated MPU-9250", model.accel_full_scale_g,
                                          model.gyro_full_scale_dps, self.counters)

    def read(self):
        board = self.board
        t_read = board.clock.now_us() * 1e-6
        timing = board.timing
        before_us = int(round(timing.before_sample_us()))
        # The plant waits through the bus time when nothing can look at it meanwhile (the next advance
        # integrates it in one piece): the samples are the history's, older than the plant's time.
        lazy = board.can_wait()
        board.waits = lazy and before_us * 1e-6 < min(timing.gyro_delay_s, timing.accel_delay_s)
        board.clock.advance_us(before_us)
        gyr, acc, mag, n_samples = board.measured_imu_motion(board.clock.now_us() * 1e-6)
        board.waits = lazy
        board.clock.advance_us(int(round(timing.imu_read_us(n_samples))) - before_us)
        board.waits = False
        board.compute_due = True
        sample = self.model.sample(t_read, gyr, acc, mag)
        self.saturation.check(sample.flags & ACC_CLIPPED, sample.flags & GYR_CLIPPED)
        return sample


class SimMotor:
    """The board contract's motor output: signed PWM, clamped to whole steps, handed to its driver
    (after the step's compute time, the first write after an IMU read) times `sign` (-1: the leads
    swapped once, by the wiring or by the board file's reverse)."""

    def __init__(self, board, driver, pwm_max, measures_latency=False, sign=1):
        self.board = board
        self.driver = driver
        self.pwm_max = pwm_max
        self.pwm = 0
        self.measures_latency = measures_latency
        self.sign = sign

    def set_pwm(self, pwm):
        board = self.board
        if board.compute_due:
            board.compute_due = False
            board.clock.advance_us(int(round(board.timing.compute_us)))
        board.catch_up()
        self.pwm = max(-self.pwm_max, min(self.pwm_max, int(pwm)))
        self.driver.command(self.sign * self.pwm, board.timing.actuation_delay_s)
        if self.measures_latency:
            board.note_actuation(self.driver.actuation_time_s())

    def stop(self):
        self.set_pwm(0)


class SimServo:
    """The board contract's servo output: the commanded angle [deg] within min_deg ... max_deg, and the
    horn's angle `horn_deg` it becomes (mirrored about centre_deg when `reverse`). The bars follow the
    horn as the wiring says (`bars_deg`); a riding plant's servo follows them."""

    def __init__(self, centre_deg=90.0, min_deg=0.0, max_deg=180.0, reverse=False, true_centre_deg=None,
                 true_reversed=False):
        self.centre_deg = centre_deg
        self.min_deg = min_deg
        self.max_deg = max_deg
        self.reverse = reverse
        self.true_centre_deg = centre_deg if true_centre_deg is None else true_centre_deg
        self.true_reversed = true_reversed
        self.angle_deg = centre_deg
        self.horn_deg = centre_deg

    def set_angle_deg(self, deg):
        deg = max(self.min_deg, min(self.max_deg, deg))
        self.angle_deg = deg
        self.horn_deg = 2.0 * self.centre_deg - deg if self.reverse else deg

    def bars_deg(self):
        """The servo's turn of the bars from straight [deg of servo angle, + = right]."""
        turn = self.horn_deg - self.true_centre_deg
        return -turn if self.true_reversed else turn


class SimEncoder:
    """Wheel speed [rad/s] from whole encoder counts over the last loop period."""

    def __init__(self, board):
        self.board = board
        self._last_counts = 0
        self._last_t_us = None

    def read_rad_s(self):
        self.board.catch_up()
        counts = int(math.floor(self.board.wheel_angle_rad * ENCODER_COUNTS_PER_REV / (2 * math.pi)))
        t = self.board.clock.now_us()
        speed = 0.0
        if self._last_t_us is not None and t > self._last_t_us:
            speed = ((counts - self._last_counts) * 2 * math.pi / ENCODER_COUNTS_PER_REV
                     / ((t - self._last_t_us) * 1e-6))
        self._last_counts, self._last_t_us = counts, t
        return speed


class SimSpeedSensor(PulseSpeed):
    """A rear-wheel pulse sensor (sbmb.hal.wheel_pulses) on the riding plant: a pulse each time the
    wheel's true angle crosses a multiple of 2 pi / pulses_per_rev, timed within the physics step."""

    def __init__(self, clock, pulses_per_rev, angle_rad=0.0):
        PulseSpeed.__init__(self, clock, pulses_per_rev)
        self._index = math.floor(angle_rad / self.pulse_angle_rad)

    def observe(self, t0_s, angle0_rad, t1_s, angle1_rad):
        """The wheel turned from angle0 at t0 to angle1 at t1 (linear in between)."""
        index = math.floor(angle1_rad / self.pulse_angle_rad)
        step = 1 if index > self._index else -1
        while index != self._index:
            edge = (self._index + (1 if step > 0 else 0)) * self.pulse_angle_rad
            self._index += step
            frac = (edge - angle0_rad) / (angle1_rad - angle0_rad)
            self.pulse(int(round((t0_s + frac * (t1_s - t0_s)) * 1e6)))


def _sign(*reversals):
    """-1 for an odd number of true reversals, else 1."""
    return -1 if sum(1 for r in reversals if r) % 2 else 1


def _servo(params, wiring, setup):
    """The SimServo the board file's [steer_servo] and the wiring make (None, None: the bike's own centre,
    nothing reversed, no limits beyond the horn's 0 ... 180 deg)."""
    centre = params.steer_servo.centre_angle_deg
    true_centre = centre if wiring is None else wiring.servo_centre_deg
    true_reversed = wiring is not None and wiring.servo_reversed
    if setup is None:
        return SimServo(centre, 0.0, 180.0, False, true_centre, true_reversed)
    return SimServo(setup.servo_centre_deg, setup.servo_min_deg, setup.servo_max_deg, setup.servo_reverse,
                    true_centre, true_reversed)


def standing_plant(params, lean_deg=0.0):
    """The standing bike's plant from the configuration ([sim] plant: 3 or 4 states), at rest at lean_deg."""
    n_states = 3 if params.sim.plant == "3state" else 4
    x0 = (math.radians(lean_deg),) + (0.0,) * (n_states - 1)
    return Plant(PlantConstants(params), n_states, params.loop.physics_rate_hz, x0)


class SimBoard:
    """A bike in simulation. `params`: the simulated bike (the truth); `lean_deg`: initial lean;
    `ideal_sensors`: a perfect IMU; `encoder`: fit a wheel encoder; `plant`: another plant than the
    standing one (the plant protocol of docs/architecture.md); a plant with `has_drive` gets the drive
    motor's driver, one with `has_steer` the servo; `speed_sensor_pulses`: fit a rear-wheel pulse sensor
    with this many pulses per turn (0: none; needs a plant that rides); `wheel_locked`: the reaction wheel
    tied to the frame (the standing plant). `wiring` (sbmb.sim.wiring.Wiring):
    how the bike is really wired, `setup` (sbmb.sim.wiring.Setup): what its board file says; None:
    the chip along the body axes, nothing reversed, the bars straight at the bike's servo centre.
    `hand_motion`, when set, is a hand carrying the bike (the frame held): an object whose `at(t_s)`
    gives the IMU's (gyr, specific force, attitude quaternion body->NED) in place of the plant's."""

    simulated = True  # no real motor: a simulated test stand may arm it (sbmb.core.arming)

    def __init__(self, params, seed=0, lean_deg=0.0, ideal_sensors=False, encoder=False, hold_until_s=0.0,
                 plant=None, speed_sensor_pulses=0, wheel_locked=False, wiring=None, setup=None):
        self.params = params
        self.wiring, self.setup = wiring, setup
        self.plant = plant if plant is not None else standing_plant(params, lean_deg)
        self._imu_motion_4state = None  # the standing 4-state plant's imu_motion, written out
        if type(self.plant) is Plant and self.plant.n_states == 4:
            from sbmb.sim.winding import imu_motion_4state

            self._imu_motion_4state = imu_motion_4state
        self.clock = VirtualClock()
        self.clock.add_listener(self._advance)
        mounting = None if wiring is None else wiring.imu_alignment
        alignment = None if setup is None else setup.imu_alignment
        if mounting == alignment:
            mounting = alignment = None  # the same signed permutation both ways: exactly no change
        self.imu_model = ImuErrorModel(params, params.loop.rate_hz, seed=seed, ideal=ideal_sensors,
                                       mounting=mounting, alignment=alignment)
        self.imu = SimImu(self, self.imu_model)
        self.timing = Timing(params)
        self.imu_model.set_noise_bands_hz(*self.timing.noise_bands_hz(params))
        self.compute_due = False
        pwm_max = params.actuator.pwm_max
        self.supply = make_supply(params)
        self.wheel_driver, self.drive_driver = motor_drivers(params)
        self.wheel_motor = SimMotor(self, self.wheel_driver, pwm_max, measures_latency=True,
                                    sign=_sign(wiring and wiring.wheel_motor_reversed, setup
                                               and setup.wheel_motor_reverse))
        self.drive_motor = SimMotor(self, self.drive_driver, pwm_max,
                                    sign=_sign(wiring and wiring.drive_motor_reversed, setup
                                               and setup.drive_motor_reverse))
        self._drivers = (self.wheel_driver, self.drive_driver)
        self._k_e_v_s = PlantConstants(params).k_e_v_s  # the wheel motor's back-EMF constant
        self._supply_current_a = 0.0  # what the drivers drew over the last step
        self._history = collections.deque(maxlen=512) if self.timing.keeps_history() else None
        self._gyro_sample_s = None
        self._last_read_s = None
        self.latency_s = []  # sample-to-actuation latency of each wheel command [s]
        self.has_drive = getattr(self.plant, "has_drive", False)
        self.has_steer = getattr(self.plant, "has_steer", False)
        self._servo = SteerServo(params) if self.has_steer else None
        self.steer_servo = _servo(params, wiring, setup)
        self.hand_motion = None
        self._servo_angle_deg = None  # the servo angle the plant was last given
        self.wheel_encoder = SimEncoder(self) if encoder else None
        self.speed_sensor = None
        if speed_sensor_pulses:
            if not self.has_drive:
                raise ValueError("a rear-wheel speed sensor needs a plant that rides")
            self.speed_sensor = SimSpeedSensor(self.clock, speed_sensor_pulses,
                                               self.plant.rear_wheel_angle_rad)
        self.commands = None
        self.wheel_angle_rad = 0.0
        self.hold_until_s = hold_until_s
        self.plant.held = hold_until_s > 0.0
        if wheel_locked:
            self.plant.wheel_locked = True
        self._pushes = []  # (start_s, torque_n_m, duration_s), sorted
        self._step_by_step = self.supply.current_dependent or any(d.current_dependent for d in self._drivers)
        self._driven_at_s = -1.0  # when the supply and drivers were last evaluated
        self._driver_hold_s = 1.0 / params.loop.rate_hz  # re-evaluated at least once a loop period
        self.waits = False  # True: a clock advance leaves the plant behind, the next one catches up
        self._remember_motion()

    def schedule_push(self, start_s, torque_n_m, duration_s):
        """An external torque [N m] on the frame (positive increases the lean) at start_s for duration_s."""
        self._pushes.append((start_s, torque_n_m, duration_s))
        self._pushes.sort()

    def can_wait(self):
        """True when the plant may fall behind the clock within a read: the board is the clock's only
        listener and the reads take remembered samples."""
        return self._history is not None and len(self.clock._listeners) == 1  # VirtualClock's, read only

    def catch_up(self):
        """The plant (and the drivers, the supply) integrated up to the clock's time."""
        if self.plant.t_s < self.clock.now_us() * 1e-6 - 1e-9:
            waits, self.waits = self.waits, False
            self._advance(None, self.clock.now_us())
            self.waits = waits

    def true_imu_motion(self):
        """True (gyr [rad/s], specific force [m/s^2], mag [uT]) in the body frame at the IMU."""
        self.catch_up()
        gyr, acc, q = self._imu_motion()
        return gyr, acc, field_in_body(q, self.imu_model.mag_field_ned_ut)

    def _imu_motion(self):
        if self.hand_motion is not None:
            return self.hand_motion.at(self.plant.t_s)
        if self._imu_motion_4state is not None:
            return self._imu_motion_4state(self.plant, self.params.imu.height_m)
        return self.plant.imu_motion(self.params.imu.height_m)

    def measured_imu_motion(self, t_read_s):
        """(gyr, specific force, mag, n) a read at t_read_s gets: the mean of the n chip samples since
        the last read, gyro and accelerometer each their DLPF delay old (the mag at the latest gyro's)."""
        if self._history is None:
            return self.true_imu_motion() + (1,)
        timing = self.timing
        samples = timing.sample_times_s(self._last_read_s, t_read_s)
        self._last_read_s = t_read_s
        n = len(samples)
        gx = gy = gz = ax = ay = az = 0.0
        for t in samples:
            g, q = self._motion_at(t - timing.gyro_delay_s, _GYR_AND_Q)
            a, = self._motion_at(t - timing.accel_delay_s, _ACC)
            gx, gy, gz = gx + g[0] / n, gy + g[1] / n, gz + g[2] / n
            ax, ay, az = ax + a[0] / n, ay + a[1] / n, az + a[2] / n
        self._gyro_sample_s = sum(samples) / n - timing.gyro_delay_s  # the mean's instant, for the latency
        return (gx, gy, gz), (ax, ay, az), field_in_body(q, self.imu_model.mag_field_ned_ut), n

    def _remember_motion(self, t_s=None):
        if self._history is not None:
            gyr, acc, q = self._imu_motion()
            self._history.append((self.plant.t_s if t_s is None else t_s, gyr, acc, q))

    def _motion_at(self, t_s, parts):
        """The remembered motion's parts (indices into (t, gyr, acc, q)) at t_s, linearly interpolated."""
        h = self._history
        newer = h[-1]
        for i in range(len(h) - 1, -1, -1):
            older = h[i]
            if older[0] <= t_s:
                if newer is older or newer[0] - older[0] <= 0.0:
                    return [older[k] for k in parts]
                w = (t_s - older[0]) / (newer[0] - older[0])
                return [tuple([a + w * (b - a) for a, b in zip(older[k], newer[k])]) for k in parts]
            newer = older
        return [h[0][k] for k in parts]  # older than anything remembered: the oldest

    def note_actuation(self, actuation_time_s):
        """The wheel command written now reaches the pins at actuation_time_s: its latency from the sample."""
        if self._gyro_sample_s is not None:
            self.latency_s.append(actuation_time_s - self._gyro_sample_s)
        else:
            self.latency_s.append(actuation_time_s - self.plant.t_s)

    def hardware_report(self):
        """What the simulated hardware went through: driver, supply, sample-to-actuation latency [ms]."""
        lat = sorted(self.latency_s)
        return {"wheel_driver": self.wheel_driver.report(), "supply": self.supply.report(),
                "latency_ms": {"mean": 1e3 * sum(lat) / len(lat) if lat else None,
                               "median": 1e3 * lat[len(lat) // 2] if lat else None,
                               "min": 1e3 * lat[0] if lat else None, "max": 1e3 * lat[-1] if lat else None}}

    def truth(self):
        """The true state for the telemetry row: true_lean_deg, true_wheel_speed_rad_s, what the wheel's
        actuators did (wheel_terminal_v: mean motor voltage, wheel_current_a, supply_v); a riding plant
        adds true_steer_deg, true_speed_m_s, x_m, y_m (north, east), heading_deg and steer_torque_n_m."""
        self.catch_up()
        t = self.plant.truth()
        row = {"true_lean_deg": math.degrees(t["lean_rad"]), "true_wheel_speed_rad_s": t["wheel_speed_rad_s"],
               "wheel_terminal_v": self.wheel_driver.applied_voltage_v,
               "wheel_current_a": self.plant.wheel_current_a(),
               "supply_v": self.supply.voltage_v(self._supply_current_a)}
        if self.has_drive:
            row.update({"true_steer_deg": math.degrees(t["steer_rad"]), "true_speed_m_s": t["speed_m_s"],
                        "x_m": t["x_m"], "y_m": t["y_m"], "heading_deg": math.degrees(t["heading_rad"]),
                        "steer_torque_n_m": t["steer_torque_n_m"]})
        return row

    def _drive_actuators(self):
        """Supply and drivers evaluated from the plant's present state, held over the next step: the
        supply at what the drivers draw (one fixed-point pass from the last step's draw), the wheel's
        driver at the wheel motor's back-EMF (the drive's takes it from its current and last source)."""
        plant, supply = self.plant, self.supply
        current, back_emf = plant.wheel_current_a(), self._k_e_v_s * plant.wheel_speed_rad_s
        drive_current = plant.drive_current_a() if self.has_drive else 0.0
        supply_v = supply.voltage_v(self._supply_current_a)
        for _ in range(2):
            source_v, series_ohm = self.wheel_driver.output(current, supply_v, back_emf)
            drive = self.drive_driver.output(drive_current, supply_v, None if self.has_drive else 0.0)
            self._supply_current_a = self.wheel_driver.supply_current_a + self.drive_driver.supply_current_a
            if not supply.sags:
                break
            settled_v = supply.voltage_v(self._supply_current_a)
            if abs(settled_v - supply_v) < 2e-3:
                break
            supply_v = settled_v
        plant.set_wheel_drive(source_v, series_ohm)
        if self.has_drive:
            plant.set_drive_drive(*drive)
        if self.has_steer and self.steer_servo.horn_deg != self._servo_angle_deg:
            self._servo_angle_deg = self.steer_servo.horn_deg
            plant.set_steer_command_rad(self._servo.linkage_ratio * math.radians(self.steer_servo.bars_deg()))

    def _snapshot_times(self, t0_s, t1_s):
        """The instants whose truth the next read (at t1_s, the next loop tick, or the bus time before its
        sample later) will average, inside (t0_s, t1_s): with Timing's dense sample output the gyro's and
        the accelerometer's own; split, the gyro's only (the accelerometer's, a millisecond or so off, are
        interpolated)."""
        if self._history is None:
            return []
        timing = self.timing
        if not timing.dense_samples:
            delay = timing.gyro_delay_s
            return [t - delay for t in timing.sample_times_s(self._last_read_s, t1_s)
                    if t0_s + 1e-9 < t - delay < t1_s - 1e-9]
        before_s = int(round(timing.before_sample_us())) * 1e-6
        if t1_s + before_s - min(timing.gyro_delay_s, timing.accel_delay_s) <= t0_s + 1e-9:
            return []  # every instant the read can report is older than this interval
        gyro_s, accel_s = timing.gyro_delay_s, timing.accel_delay_s
        instants = []
        for t in timing.sample_times_s(self._last_read_s, t1_s + before_s):
            instants.append(t - gyro_s)
            instants.append(t - accel_s)
        lo, hi = t0_s + 1e-9, t1_s - 1e-9
        return sorted(set([t for t in instants if lo < t < hi]))

    def _advance_sampling(self, t_s, dt_s, instants):
        """plant.advance(dt_s) from t_s on the plant's own step grid, remembering the motion at the
        instants (taken from the front of the list) inside it by dense output: a side step from the
        start of the step that contains each, the plant's state left as the grid's."""
        plant = self.plant
        if self.hand_motion is None and hasattr(plant, "advance_sampled"):  # the plant's own dense output
            self._history.extend(plant.advance_sampled(dt_s, instants, self.params.imu.height_m))
            return
        steps = max(1, int(math.ceil(dt_s / plant.max_dt_s - 1e-9)))
        h = dt_s / steps
        done = 0
        while instants and instants[0] < t_s + dt_s - 1e-9:
            instant = instants.pop(0)
            offset = instant - t_s
            k = min(int(offset / h), steps - 1)
            if k > done:
                plant.advance((k - done) * h)
                done = k
            x, t = plant.x, plant.t_s
            plant.advance(offset - k * h)
            self._remember_motion(instant)  # at the read's own instant, exactly as it will look it up
            plant.x, plant.t_s = x, t
        plant.advance(dt_s - done * h)

    def _drivers_due(self, t_s):
        """True when the supply and drivers must be evaluated at t_s: a driver's scheduled change is due,
        they depend on the current, or a loop period has passed since they were last evaluated (the
        back-EMF they are evaluated at moves by millivolts meanwhile)."""
        if self._step_by_step or t_s - self._driven_at_s >= self._driver_hold_s - 1e-9:
            return True
        for driver in self._drivers:
            pending = driver._pending  # its next_event_s, without the property's call
            if pending and pending[0][0] <= t_s + 1e-9:
                return True
        return False

    def _advance(self, t0_us, t1_us):
        """Integrates the plant up to t1_us in pieces split at the scripted events and the drivers'
        scheduled changes (and in physics steps when an actuator must be re-evaluated as the current
        changes); the instants the next read will report are remembered by dense output (Timing's
        dense_samples) or split at."""
        if self.waits:
            return
        plant, t_end = self.plant, t1_us * 1e-6
        snapshots = self._snapshot_times(plant.t_s, t_end)
        dense = self.timing.dense_samples
        drivers, pushes, supply = self._drivers, self._pushes, self.supply
        encoder, sensor = self.wheel_encoder, self.speed_sensor
        while plant.t_s < t_end - 1e-9:
            t = plant.t_s
            if plant.held and t >= self.hold_until_s - 1e-9:
                plant.held = False
            if pushes and pushes[0][0] <= t + 1e-9:
                _, torque, duration = pushes.pop(0)
                plant.push(torque, duration)
            if self._drivers_due(t):
                # first: it applies the drivers' changes due now, so their next ones count below
                self._drive_actuators()
                self._driven_at_s = t
            t_next = min(t_end, t + plant.max_dt_s) if self._step_by_step else t_end
            for driver in drivers:
                pending = driver._pending  # its next_event_s, without the property's call
                if pending and t + 1e-9 < pending[0][0] < t_next:
                    t_next = pending[0][0]
            while snapshots and snapshots[0] <= t + 1e-9:
                snapshots.pop(0)
            if snapshots and snapshots[0] < t_next and not dense:
                t_next = snapshots[0]
            if plant.held and self.hold_until_s < t_next:
                t_next = self.hold_until_s
            if pushes and pushes[0][0] < t_next:
                t_next = pushes[0][0]
            if t < plant.push_until_s < t_next:
                t_next = plant.push_until_s
            if t_end - t_next < 1e-9:
                t_next = t_end
            if encoder is not None:
                w0 = plant.wheel_speed_rad_s
            if sensor is not None:
                a0 = plant.rear_wheel_angle_rad
            dt = t_next - t
            if dense and snapshots and snapshots[0] < t_next - 1e-9:
                self._advance_sampling(t, dt, snapshots)
            else:
                plant.advance(dt)
            supply.advance(dt, self._supply_current_a)
            for driver in drivers:
                driver.advance(dt)
            if encoder is not None:
                self.wheel_angle_rad += 0.5 * (w0 + plant.wheel_speed_rad_s) * dt
            if sensor is not None:
                sensor.observe(t, a0, t_next, plant.rear_wheel_angle_rad)
            if not dense or t_next == t_end:  # dense: the reads' instants are remembered; this is a fallback
                self._remember_motion()
        plant.t_s = t_end

    def battery_voltage_v(self):
        """The supply's voltage [V] under the drivers' present draw (what a board's ADC would read)."""
        self.catch_up()
        return self.supply.voltage_v(self._supply_current_a)

    def emergency_stop(self):
        """Motors off (the output watchdog's trip)."""
        self.wheel_motor.stop()
        self.drive_motor.stop()

    def close(self):
        self.wheel_motor.stop()
        self.drive_motor.stop()


# The [sim] table of a sim board file: option -> default (None: not set); and the numbers' ranges.
SIM_OPTIONS = {"lean_deg": 0.0, "hold_s": 0.0, "encoder": False, "ideal_sensors": False, "seed": 0,
               "arm_s": None, "wheel_locked": False, "plant": "standing"}
SIM_PLANTS = ("standing", "riding")  # sbmb.sim.plant (the bike on its stand), sbmb.sim.riding_plant
SIM_RANGES = {"lean_deg": (-45.0, 45.0), "hold_s": (0.0, 1e9), "seed": (0, 2 ** 31), "arm_s": (0.0, 3600.0)}


def read_sim_board(board_config, params, overrides=None):
    """(options, setup, wiring) of a sim board file: its [sim] options with the keyword overrides, its fix
    keys (sbmb.sim.wiring.Setup) and its [sim.wiring] (Wiring); ConfigError names the file and the key."""
    from sbmb import checks
    from sbmb.errors import ConfigError
    from sbmb.hal.board_sections import read_board_sections
    from sbmb.sim import wiring as wiring_module

    where = board_config.get("_path", "sim board")
    sim_table = board_config.get("sim", {})
    wiring_table = sim_table.get("wiring") if isinstance(sim_table, dict) else None
    if isinstance(sim_table, dict) and "wiring" in sim_table:
        board_config = dict(board_config, sim=dict((k, v) for k, v in sim_table.items() if k != "wiring"))
    read = read_board_sections(board_config, dict(wiring_module.SECTIONS, sim=SIM_OPTIONS), (), "sim board")
    options = read["sim"]
    for key, value in (overrides or {}).items():
        if key not in SIM_OPTIONS:
            raise ConfigError("%s: unknown sim board option %r (known: %s)"
                              % (where, key, ", ".join(SIM_OPTIONS)))
        options[key] = value
    for key, (lo, hi) in SIM_RANGES.items():
        if options[key] is not None:
            checks.number(options[key], "%s: [sim] %s" % (where, key), lo, hi)
    return (options, wiring_module.check_setup(read, where),
            wiring_module.read_wiring(wiring_table, params, where))


def open_sim_board(board_config, params=None, **overrides):
    """Board factory for `sbmb.boards.open_board("sim")`; keyword overrides win over the [sim] table.
    The board file's fix keys and its [sim.wiring] (sbmb.sim.wiring) say how the bike is set up."""
    from sbmb.errors import ABSENT, ConfigError, SensorFault
    from sbmb.params import load_params

    overrides.pop("imu_only", None)  # the simulated board's motors are harmless
    params = params if params is not None else load_params()
    options, setup, wiring = read_sim_board(board_config, params, overrides)
    if setup.imu_address != wiring.imu_address:
        raise SensorFault("no MPU-9250 answers at 0x%02X ([imu] address in %s): check the wiring and the "
                          "address (0x68, or 0x69 with AD0 high)"
                          % (setup.imu_address, board_config.get("_path", "sim board")), ABSENT)
    plant = None
    if options["plant"] not in SIM_PLANTS:
        raise ConfigError("%s: [sim] plant = %r: expected one of %s"
                          % (board_config.get("_path", "sim board"),
                             options["plant"], ", ".join(SIM_PLANTS)))
    if options["plant"] == "riding":
        if options["wheel_locked"]:
            raise ConfigError("%s: [sim] wheel_locked needs the standing plant"
                              % board_config.get("_path", "sim board"))
        plant = RidingPlant(params, params.sim.ride_physics_rate_hz,
                            lean_rad=math.radians(options["lean_deg"]))
    board = SimBoard(
        params, seed=options["seed"], lean_deg=options["lean_deg"], ideal_sensors=options["ideal_sensors"],
        encoder=options["encoder"], hold_until_s=options["hold_s"], wheel_locked=options["wheel_locked"],
        wiring=wiring, setup=setup, plant=plant,
    )
    board.scripted_arm_s = options.get("arm_s")  # a test stand's arm request (sbmb run); None: never
    return board
