"""The telemetry row (one per loop period) and the CSV sink that writes it (MicroPython-safe).

The loop fills one row, a dict `name -> value`, each period and hands it to every sink in
`BalanceLoop.sinks` (`sink.write(row)`). Every row of a run has the same keys; None means "no value this
period" (no new magnetometer sample, no encoder, not armed): an empty CSV cell, a field left out of an
MCAP message. FIELDS documents every key with its unit; units are also in the names (SI inside, degrees
where people read angles). Body frame FRD, quaternions (w, x, y, z) body -> NED.

Adding a field: add `(name, unit, meaning)` to FIELDS (a test fails on an undocumented key), fill it in
every row where it is produced (`BalanceLoop._publish`, or the board's `truth()` for simulated truth),
and list it in EXACT_FIELDS when `sbmb replay` needs it back exactly. Writers, readers, `sbmb plot` and
the MCAP schema pick it up by themselves.
"""

# (name, unit, meaning), in the order of the CSV columns
FIELDS = (
    # sim.csv's columns since the first release, first and in this order
    ("t_s", "s", "time since the end of the calibration hold (negative while held)"),
    ("state", "", "supervisor state: calibrating, disarmed, armed, fault (latched), stopped (run ended)"),
    ("lean_deg", "deg", "lean (roll) estimate; > 0 right side down"),
    ("lean_rate_deg_s", "deg/s", "lean rate: bias-corrected roll gyro"),
    ("target_deg", "deg", "target lean"),
    ("wheel_speed_est_rad_s", "rad/s",
     "wheel speed the controller used (encoder or its model-based estimate)"),
    ("pwm", "-pwm_max..pwm_max", "reaction-wheel PWM written to the board"),
    ("voltage_v", "V",
     "reaction-wheel voltage that PWM stands for (what the controller is told was applied)"),
    ("true_lean_deg", "deg", "simulation only: the bike's true lean"),
    ("true_wheel_speed_rad_s", "rad/s", "simulation only: the wheel's true speed relative to the frame"),
    # time and loop timing
    ("t_us", "us", "the loop's monotonic clock at the start of this period (MCAP log time)"),
    ("lateness_us", "us", "start of this period after its deadline"),
    ("step_us", "us", "duration of the previous period's step"),
    ("overruns", "count", "periods whose step ended after the next deadline, so far"),
    # supervisor
    ("fault", "", "the latched fault's reason (fall, sensor fault...); empty when none"),
    ("fault_code", "",
     "the latched fault's code (sbmb.core.failsafe: imu_stuck, fell, loop_stall...); empty when none"),
    ("failsafe", "", "active failsafes that keep balancing, space-separated (rc_link_lost, "
     "speed_implausible); empty when none"),
    ("event", "", "the supervisor's last change or refusal this period (armed by RC app, arm refused: ...)"),
    ("param_change", "", "parameters swapped in at the start of this period, '; '-separated: NAME=NEW "
     "(was OLD, by SOURCE), SOURCE page, line (the RC link's line protocol); empty when none"),
    # raw IMU: body frame as read, before the calibration file
    ("gyr_raw_x_rad_s", "rad/s", "gyro x as read"),
    ("gyr_raw_y_rad_s", "rad/s", "gyro y as read"),
    ("gyr_raw_z_rad_s", "rad/s", "gyro z as read"),
    ("acc_raw_x_m_s2", "m/s^2", "specific force x as read"),
    ("acc_raw_y_m_s2", "m/s^2", "specific force y as read"),
    ("acc_raw_z_m_s2", "m/s^2", "specific force z as read"),
    ("mag_raw_x_ut", "uT", "magnetic field x as read (empty: no new sample)"),
    ("mag_raw_y_ut", "uT", "magnetic field y as read"),
    ("mag_raw_z_ut", "uT", "magnetic field z as read"),
    # calibrated IMU (after the calibration file, before the start-up gyro bias is removed); empty
    # when the run applied no calibration file (then they equal the raw values)
    ("gyr_x_rad_s", "rad/s", "gyro x calibrated"),
    ("gyr_y_rad_s", "rad/s", "gyro y calibrated"),
    ("gyr_z_rad_s", "rad/s", "gyro z calibrated"),
    ("acc_x_m_s2", "m/s^2", "specific force x calibrated"),
    ("acc_y_m_s2", "m/s^2", "specific force y calibrated"),
    ("acc_z_m_s2", "m/s^2", "specific force z calibrated"),
    ("mag_x_ut", "uT", "magnetic field x calibrated"),
    ("mag_y_ut", "uT", "magnetic field y calibrated"),
    ("mag_z_ut", "uT", "magnetic field z calibrated"),
    ("wheel_speed_enc_rad_s", "rad/s", "reaction wheel relative to the frame from the encoder (empty: none)"),
    ("speed_m_s", "m/s", "forward speed from a sensor or estimate (empty: unknown)"),
    # estimates
    ("acc_lean_deg", "deg", "lean from the calibrated accelerometer alone"),
    ("qw", "", "attitude estimate quaternion w (body -> NED)"),
    ("qx", "", "attitude estimate quaternion x"),
    ("qy", "", "attitude estimate quaternion y"),
    ("qz", "", "attitude estimate quaternion z"),
    ("gyro_bias_x_rad_s", "rad/s", "gyro bias estimate x (start-up average + estimator)"),
    ("gyro_bias_y_rad_s", "rad/s", "gyro bias estimate y"),
    ("gyro_bias_z_rad_s", "rad/s", "gyro bias estimate z"),
    # setpoints (what the rider asks for)
    ("steer_cmd_deg", "deg", "rider's steer / turn command, + = right"),
    ("speed_cmd_m_s", "m/s", "commanded forward speed"),
    # controller terms: the wheel voltage before the limit is their sum
    ("u_lean_v", "V", "state feedback -K_lean (lean - target)"),
    ("u_rate_v", "V", "state feedback -K_rate lean rate"),
    ("u_wheel_v", "V", "state feedback -K_wheel wheel speed"),
    ("u_p_v", "V", "PID proportional term"),
    ("u_i_v", "V", "PID integral term"),
    ("u_d_v", "V", "PID derivative term (on the measured rate)"),
    # outputs
    ("drive_pwm", "-pwm_max..pwm_max", "drive-motor PWM as last written (empty: no drive motor)"),
    ("steer_deg", "deg", "steer angle relative to straight the loop asks of the servo: the controller's, "
     "else the rider's command; + = right"),
    ("drive_voltage_v", "V", "drive-motor voltage its PWM stands for (empty: the loop does not drive)"),
    # simulation only: the riding plant's (sbmb ride) true state
    ("true_steer_deg", "deg", "simulation only: the bars' true steer angle, + = right"),
    ("true_speed_m_s", "m/s", "simulation only: the bike's true forward speed"),
    ("x_m", "m", "simulation only: the rear contact point north of the start"),
    ("y_m", "m", "simulation only: the rear contact point east of the start"),
    ("heading_deg", "deg", "simulation only: the heading from north, + = turned right"),
    ("steer_torque_n_m", "N m", "simulation only: the torque about the steer axis the servo supplies to "
     "impose the steer (the Whipple steer row), + = turning the bars right"),
    # simulation only: what the simulated actuator really did (sbmb.sim.actuators, sbmb.sim.battery)
    ("wheel_terminal_v", "V",
     "simulation only: the wheel motor's mean terminal voltage the driver delivered"),
    ("wheel_current_a", "A", "simulation only: the wheel motor's current (mean over the PWM period)"),
    ("supply_v", "V", "simulation only: the supply's voltage under the drivers' load (battery sag)"),
)

UNITS = dict((name, unit) for name, unit, _ in FIELDS)
_ORDER = dict((f[0], i) for i, f in enumerate(FIELDS))
TEXT_FIELDS = ("state", "fault", "fault_code", "failsafe", "event", "param_change")
INTEGER_FIELDS = ("t_us", "lateness_us", "step_us", "overruns", "pwm", "drive_pwm")

# Written so that they read back bit for bit: what `sbmb replay` feeds back into the loop, and the
# lean estimate and wheel-speed estimate it compares with.
EXACT_FIELDS = (
    "t_us",
    "gyr_raw_x_rad_s", "gyr_raw_y_rad_s", "gyr_raw_z_rad_s",
    "acc_raw_x_m_s2", "acc_raw_y_m_s2", "acc_raw_z_m_s2",
    "mag_raw_x_ut", "mag_raw_y_ut", "mag_raw_z_ut",
    "gyr_x_rad_s", "gyr_y_rad_s", "gyr_z_rad_s",
    "acc_x_m_s2", "acc_y_m_s2", "acc_z_m_s2",
    "mag_x_ut", "mag_y_ut", "mag_z_ut",
    "wheel_speed_enc_rad_s", "speed_m_s",
    "target_deg", "steer_cmd_deg", "speed_cmd_m_s",
    "pwm", "voltage_v",
    "lean_deg", "wheel_speed_est_rad_s",
)


class CsvLog:
    """A telemetry sink: a header, then one line per `write(row)` (a dict) in `columns` order (default:
    the first row's keys in FIELDS order), a missing or None value left empty. EXACT_FIELDS are written
    exactly (repr), the rest with 6 significant digits. Flushes every `flush_every` rows (1: every row)."""

    def __init__(self, path, columns=None, flush_every=1):
        self.path = path
        self.columns = tuple(columns) if columns is not None else None
        self._formats = None
        self._file = open(path, "w")
        self._flush_every = flush_every
        self._pending = 0
        if self.columns is not None:
            self._start(self.columns)

    def _start(self, columns):
        self.columns = column_order(columns)
        self._formats = tuple(_exact if c in EXACT_FIELDS else _short for c in self.columns)
        self._file.write(",".join(self.columns) + "\n")
        self._file.flush()

    def write(self, row):
        if self._formats is None:
            self._start(row)
        get = row.get
        cells = []
        append = cells.append
        for c, f in zip(self.columns, self._formats):
            value = get(c)
            if value is None:
                append("")
            elif type(value) is float:  # the common case, written as _short / _exact would
                append(repr(value) if f is _exact else "%.6g" % value)
            else:
                append(f(value))
        self._file.write(",".join(cells) + "\n")
        self._pending += 1
        if self._pending >= self._flush_every:
            self._file.flush()
            self._pending = 0

    def close(self):
        if self._file is not None:
            self._file.close()
            self._file = None


def column_order(names):
    """The names in FIELDS order, undocumented ones after them in sorted order (a row's own key order is
    not kept by every interpreter: MicroPython's dicts are not ordered)."""
    known = sorted([n for n in names if n in _ORDER], key=lambda n: _ORDER[n])
    return tuple(known + sorted([n for n in names if n not in _ORDER]))


def _text(value):
    if value is None:
        return ""
    text = str(value)
    if "," in text or '"' in text or "\n" in text:
        return '"' + text.replace('"', '""').replace("\n", " ") + '"'
    return text


def _short(value):
    if isinstance(value, float):
        return "%.6g" % value
    return _text(value)


def _exact(value):
    if isinstance(value, float):
        return repr(value)
    return _text(value)

