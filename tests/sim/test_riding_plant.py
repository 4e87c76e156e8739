"""The riding plant: its hot path against its equations, v = 0 against the standing plant, the servo's
range and rate, the drive against its ratings, the IMU's kinematics in a steady turn, the pulse sensor."""

import math

import pytest

from sbmb.control.drive import DriveConstants
from sbmb.control.plant_constants import PlantConstants
from sbmb.control.steer_servo import SteerServo
from sbmb.control.whipple import canonical_matrices
from sbmb.params import load_params
from sbmb.sim.hardware import thesis_model
from sbmb.sim.board import SimBoard
from sbmb.sim.kinematics import lean_frame_motion
from sbmb.sim.plant import Plant
from sbmb.sim.riding_plant import RidingPlant


@pytest.fixture(scope="module")
def params():
    # The riding logic on the thesis model (3-state, idealized hardware): behind the shipped L293D and 2S
    # battery the drive's PWM, scaled for 6 V, runs the bike faster than commanded.
    return thesis_model(load_params())


def rk4_of_the_equations(plant, duration_s):
    """The generic RK4 over RidingPlant._derivatives, step for step like advance()."""
    steps = max(1, int(math.ceil(duration_s / plant.max_dt_s - 1e-9)))
    h = duration_s / steps
    f, x = plant._derivatives, plant.x
    for _ in range(steps):
        k1 = f(x)
        k2 = f(tuple(a + 0.5 * h * b for a, b in zip(x, k1)))
        k3 = f(tuple(a + 0.5 * h * b for a, b in zip(x, k2)))
        k4 = f(tuple(a + h * b for a, b in zip(x, k3)))
        x = tuple(a + h / 6 * (p + 2 * (q + r) + s) for a, p, q, r, s in zip(x, k1, k2, k3, k4))
    plant.x = x
    plant.t_s += duration_s


def test_the_written_out_hot_path_integrates_the_same_equations(params):
    fast, slow = RidingPlant(params, 250.0, 0.01), RidingPlant(params, 250.0, 0.01)
    for p in (fast, slow):
        p.set_drive_drive(3.0, 0.5)
        p.set_wheel_drive(0.5, 1.0)
        p.push(0.01, 0.3)
    for i in range(60):
        for p in (fast, slow):
            p.set_steer_command_rad(0.3 * math.sin(0.3 * i))
        fast.advance(0.01)
        rk4_of_the_equations(slow, 0.01)
    assert fast.x[4] > 0.2 and abs(fast.x[8]) > 1e-3  # it drove and turned
    assert max(abs(a - b) for a, b in zip(fast.x, slow.x)) < 1e-12


def test_the_written_out_hot_path_steps_the_4_state_winding_as_its_equations(params):
    """With the 4-state motor each step is the winding's closed-form transient, then RK4 of the
    mechanics with the current settled (the held frame's generic path), then the current."""
    p = params.replace(sim__plant="4state")
    fast, slow = RidingPlant(p, 250.0, 0.01), RidingPlant(p, 250.0, 0.01)
    for plant in (fast, slow):
        plant.set_drive_drive(3.0, 0.5)
        plant.push(0.01, 0.3)
    for i in range(60):
        for plant in (fast, slow):
            plant.set_steer_command_rad(0.3 * math.sin(0.3 * i))
            plant.set_wheel_drive(2.0 * math.sin(0.7 * i), 1.0 + 0.5 * math.cos(0.2 * i))
        fast.advance(0.01)
        steps = 3  # 0.01 s at 250 Hz, as advance() cuts it
        h = 0.01 / steps
        for _ in range(steps):
            transient = slow._electrical_transient(h)
            rk4_of_the_equations(slow, h)
            slow.x = slow.x[:9] + (slow._settled_current_a(slow.wheel_speed_rad_s) + transient,)
    assert fast.x[4] > 0.2 and abs(fast.x[9]) > 0.05  # it drove, and the winding carried a current
    assert max(abs(a - b) for a, b in zip(fast.x, slow.x)) < 1e-12


class FrameAsRidingModel(PlantConstants):
    """The standing plant's constants with the lean inertia and gravity torque of [geometry]: Mf (the rear
    frame without the wheel's spin inertia) and -g K0_ll."""

    def __init__(self, params):
        PlantConstants.__init__(self, params)
        M, _, K0, _ = canonical_matrices(params.geometry, params.bike.g_m_s2)
        self.lean_inertia_kg_m2 = M[0][0]
        self.gravity_torque_n_m = -params.bike.g_m_s2 * K0[0][0]


# (lean [rad], lean rate [rad/s], wheel speed [rad/s], current [A]): the 3-state riding plant, stepped
# as the standing plant is, is its equation; the 4-state one, stepping 10 ms with the winding's current
# solved in closed form, against the standing plant's RK4 of the current at 0.45 ms
TOLERANCES = {"3state": (1e-9, 1e-8, 1e-7, 1e-9), "4state": (2e-6, 2e-5, 1e-4, 2e-4)}


@pytest.mark.parametrize("plant_kind", ["3state", "4state"])
def test_at_standstill_with_the_bars_held_the_lean_is_the_standing_plants(params, plant_kind):
    p = params.replace(sim__plant=plant_kind)
    c = FrameAsRidingModel(p)
    # [geometry] is the prototype: its lean inertia and gravity torque are [bike]'s
    standing_c = PlantConstants(p)
    assert c.lean_inertia_kg_m2 == pytest.approx(standing_c.lean_inertia_kg_m2, rel=1e-3)
    assert c.gravity_torque_n_m == pytest.approx(standing_c.gravity_torque_n_m, rel=1e-3)
    n = 3 if plant_kind == "3state" else 4
    riding = RidingPlant(p, p.sim.ride_physics_rate_hz, lean_rad=0.05)
    standing = Plant(c, n, 1000.0, (0.05,) + (0.0,) * (n - 1))
    tol_lean, tol_rate, tol_wheel, tol_current = TOLERANCES[plant_kind]
    if plant_kind == "3state":
        riding.max_dt_s = standing.max_dt_s
    for i in range(300):  # 3 s, each catching its fall with the same feedback, and a push
        if i == 100:
            riding.push(0.05, 0.05)
            standing.push(0.05, 0.05)
        for plant, lean, rate in ((riding, riding.x[0], riding.lean_rate_rad_s()),
                                  (standing, standing.x[0], standing.x[1])):
            plant.set_wheel_drive(max(-6.0, min(6.0, 300.0 * lean + 30.0 * rate)), 0.5)
            plant.advance(0.01)
        t = riding.truth()
        assert t["lean_rad"] == pytest.approx(standing.x[0], abs=tol_lean)
        assert t["lean_rate_rad_s"] == pytest.approx(standing.x[1], abs=tol_rate)
        assert t["wheel_speed_rad_s"] == pytest.approx(standing.x[2], abs=tol_wheel)
        assert riding.wheel_current_a() == pytest.approx(standing.wheel_current_a(), abs=tol_current)
    assert t["speed_m_s"] == 0.0 and t["x_m"] == 0.0 and t["heading_rad"] == 0.0
    assert max(abs(standing.x[0]), abs(standing.x[2])) > 0.01  # something happened


def test_the_servo_never_leaves_its_range_or_exceeds_its_rate(params):
    plant = RidingPlant(params, 1000.0)
    servo = SteerServo(params)
    plant.held = True  # only the servo moves
    steers = []
    for command in (2.0, -2.0, 0.01, -0.3, 0.0):  # beyond both ends, small and mid steps
        plant.set_steer_command_rad(command)
        for _ in range(1000):
            plant.advance(0.001)
            steers.append(plant.x[3])
    assert max(steers) <= servo.max_rad + 1e-12 and min(steers) >= servo.min_rad - 1e-12
    assert max(steers) == pytest.approx(servo.max_rad, abs=1e-6)  # it reached the end stops
    assert min(steers) == pytest.approx(servo.min_rad, abs=1e-6)
    rates = [abs(b - a) / 0.001 for a, b in zip(steers, steers[1:])]
    assert max(rates) <= servo.max_rate_rad_s * (1 + 1e-9)
    assert max(rates) == pytest.approx(servo.max_rate_rad_s, rel=1e-6)  # big steps slew at the limit
    # a small step is the first-order lag: 1 - 1/e of the way after one time constant
    plant.x = (0.0,) * 10
    plant.set_steer_command_rad(0.01)
    plant.advance(servo.time_constant_s)
    assert plant.x[3] == pytest.approx(0.01 * (1 - math.exp(-1)), rel=1e-6)


def test_the_drive_free_runs_at_the_rated_speed_and_stalls_at_the_rated_current(params):
    p = params.replace(drive__rolling_resistance=0.0)
    plant = RidingPlant(p, 200.0)
    plant.set_drive_drive(p.drive.nominal_voltage_v, 0.0)
    assert plant.drive_current_a() == pytest.approx(p.drive.stall_current_a)
    plant.advance(30.0)
    rated_m_s = (p.drive.free_run_speed_rpm / p.drive.gear_ratio * 2 * math.pi / 60
                 * p.geometry.rear_wheel_radius_m)
    assert plant.x[4] == pytest.approx(rated_m_s, rel=1e-4)
    assert plant.drive_current_a() == pytest.approx(p.drive.free_run_current_a, rel=1e-3)
    assert plant.truth()["x_m"] == pytest.approx(plant.x[5]) and plant.truth()["y_m"] == 0.0  # straight ahead


def test_rolling_resistance_stops_a_coasting_bike(params):
    plant = RidingPlant(params, 200.0, speed_m_s=1.0)
    d = DriveConstants(params)
    plant.set_drive_drive(0.0, 1e6)  # the drive's leads open: coasting
    plant.advance(1.0)
    decel_expected = d.resist_force_n / d.effective_mass_kg  # friction and rolling resistance alone
    assert plant.x[4] == pytest.approx(1.0 - decel_expected, rel=1e-3)
    plant.advance(5.0)
    assert abs(plant.x[4]) < 0.01


def test_standing_imu_kinematics_are_the_standing_plants(params):
    plant = RidingPlant(params, 1000.0, lean_rad=0.1)
    plant.set_wheel_drive(2.0, 0.0)
    plant.advance(0.05)
    gyr, acc, q = plant.imu_motion(0.07)
    lean, rate = plant.x[0], plant.lean_rate_rad_s()
    lean_acc = plant._derivatives(plant.x)[1] / plant.frame_inertia_kg_m2
    g2, a2 = lean_frame_motion(lean, rate, lean_acc, 0.07, 9.81)
    assert gyr == pytest.approx(g2, abs=1e-12) and acc == pytest.approx(a2, abs=1e-9)
    assert q == pytest.approx((math.cos(lean / 2), math.sin(lean / 2), 0.0, 0.0))


def test_a_steady_turn_reads_as_a_coordinated_turn(params):
    """Leaned at the balance of its turn, the IMU feels no sideways force, the load factor 1/cos(lean)
    downwards, and turns at v / R about the vertical; the path is a circle of radius R."""
    v, steer = 1.5, math.radians(8.0)
    plant = RidingPlant(params, 500.0)
    plant.set_steer_command_rad(steer)
    gm = params.geometry
    # the lean the plant's lean row balances at (no wheel torque): g K0_ll sin(lean) = -(g K0_ls steer + v^2
    # K2_ls tan steer)
    sin_lean = -(plant.g_k0_12 * steer + plant.k2_12 * v * v * math.tan(steer)) / plant.g_k0_11
    lean = math.asin(sin_lean)
    plant.x = (lean, 0.0, 0.0, steer, v, 0.0, 0.0, 0.0, 0.0, 0.0)  # the servo arrived: steer' = 0
    plant.set_drive_drive(DriveConstants(params).voltage_v(v), 0.0)
    d = plant._derivatives(plant.x)
    assert abs(d[1]) < 1e-9 and abs(d[4]) < 1e-9  # balanced and holding its speed
    yaw_rate = v * math.tan(steer) * math.cos(gm.steer_axis_tilt_rad) / (gm.wheelbase_m * math.cos(lean))
    gyr, acc, _ = plant.imu_motion(0.07)
    assert gyr == pytest.approx((0.0, yaw_rate * math.sin(lean), yaw_rate * math.cos(lean)), abs=1e-12)
    assert acc[0] == pytest.approx(0.0, abs=1e-9)
    # sideways: v r cos(lean) - g sin(lean) minus the IMU's own circle (h r^2 sin cos); small, not zero:
    # the front frame's and the wheels' terms make the Whipple balance differ from a point mass's
    assert abs(acc[1]) < 0.05 * 9.81 * math.sin(lean)
    assert acc[2] == pytest.approx(-9.81 / math.cos(lean), rel=0.01)
    # the point-mass lean of this turn, tan(lean) = v r / g, is within 5 % of the Whipple balance
    assert math.atan(v * yaw_rate / 9.81) == pytest.approx(lean, rel=0.05)
    north, east = [], []
    for _ in range(200):
        plant.advance(0.01)
        north.append(plant.x[6])
        east.append(plant.x[7])
        plant.x = (lean, 0.0, 0.0) + plant.x[3:]  # hold the balance (the lean alone is unstable)
    radius = v / yaw_rate
    centre = (0.0, radius)  # heading north, turning right: the centre lies east
    for n, e in zip(north, east):
        assert math.hypot(n - centre[0], e - centre[1]) == pytest.approx(radius, rel=1e-6)


def test_the_pulse_sensor_sees_the_rear_wheel_turn(params):
    plant = RidingPlant(params, 200.0, speed_m_s=0.8)
    board = SimBoard(params, plant=plant, speed_sensor_pulses=8)
    board.drive_motor.set_pwm(round(DriveConstants(params).voltage_v(0.8) / 6.0 * 255))  # about 0.8 m/s
    board.clock.sleep_until_us(1000000)
    wheel_rad_s = plant.x[4] / params.geometry.rear_wheel_radius_m
    assert wheel_rad_s == pytest.approx(0.8 / 0.03, rel=0.01)
    assert board.speed_sensor.pulses == math.floor(plant.rear_wheel_angle_rad / (2 * math.pi / 8))
    assert board.speed_sensor.read_rad_s() == pytest.approx(wheel_rad_s, rel=1e-3)


def _turning_plant(params, physics_hz, held=False):
    """A riding plant at 1 m/s, leaned, its bars swinging the other way, pushed, the wheel driven."""
    p = RidingPlant(params, physics_hz, lean_rad=0.05, speed_m_s=1.0)
    p.set_wheel_drive(3.0, 2.0)
    p.set_drive_drive(4.0, 1.0)
    p.set_steer_command_rad(0.2)
    p.push(0.02, 1.0)
    p.advance(0.3)
    p.set_steer_command_rad(-0.3)
    p.held = held
    return p


def _copy(plant, params, physics_hz):
    other = RidingPlant(params, physics_hz)
    for name in ("x", "t_s", "source_v", "series_ohm", "drive_source_v", "drive_series_ohm", "steer_cmd_rad",
                 "held", "_push_torque_n_m", "push_until_s"):
        setattr(other, name, getattr(plant, name))
    return other


@pytest.mark.parametrize("plant_kind", ["3state", "4state"])
def test_dense_output_reads_within_a_tenth_of_the_chips_resolution(plant_kind):
    """The IMU's motion at instants inside a 100 Hz step, from the step's ends (Hermite), against RK4 at
    10 us from the same start: within a tenth of the configured ranges' one count (the chip cannot tell
    less), while the step itself stays the grid's."""
    from sbmb.sim.imu_model import ACCEL_LSB_PER_G, GYRO_LSB_PER_DPS

    params = load_params().replace(sim__plant=plant_kind)
    gyro_count = math.radians(1.0) / GYRO_LSB_PER_DPS[params.imu.gyro_full_scale_dps]  # [rad/s]
    accel_count = params.bike.g_m_s2 / ACCEL_LSB_PER_G[params.imu.accel_full_scale_g]  # [m/s^2]
    coarse = _turning_plant(params, 100.0)
    grid = _copy(coarse, params, 100.0)
    t0, h = coarse.t_s, 0.0085
    instants = [t0 + h * k / 7 for k in range(1, 7)] + [t0 + h + 1e-3]
    motions = coarse.advance_sampled(h, instants, params.imu.height_m)
    assert [m[0] for m in motions] == [t0 + h * k / 7 for k in range(1, 7)]
    assert instants == [t0 + h + 1e-3]  # the one after the step is left for the next
    for t, gyr, acc, _ in motions:
        fine = _copy(grid, params, 1e5)
        fine.advance(t - t0)
        true_gyr, true_acc, _ = fine.imu_motion(params.imu.height_m)
        assert max(abs(a - b) for a, b in zip(gyr, true_gyr)) < 0.1 * gyro_count
        assert max(abs(a - b) for a, b in zip(acc, true_acc)) < 0.1 * accel_count
    grid.advance(h)
    assert coarse.x == grid.x and coarse.t_s == grid.t_s  # bit for bit the plain step


def test_dense_output_of_a_held_frame_is_side_steps_from_the_steps_start(params):
    """Held by hand the frame's motion is taken by side steps (bit for bit what a side step gives)."""
    plant = _turning_plant(params, 100.0, held=True)
    side = _copy(plant, params, 100.0)
    t0 = plant.t_s
    motions = plant.advance_sampled(0.02, [t0 + 0.004, t0 + 0.013], 0.1)
    side.advance(0.01)
    x, t = side.x, side.t_s
    side.advance((t0 + 0.013 - t0) - 0.01)
    assert motions[1][1:] == side.imu_motion(0.1)
    side.x, side.t_s = x, t
    side.advance(0.01)
    assert plant.x == side.x and len(motions) == 2 and motions[0][0] == t0 + 0.004
