"""The riding design model and the riding controllers (riding-wheel, riding-lqr) in closed loop on the
linearized riding model, sampled exactly (ZOH) at the loop rate; the controllers are the runtime ones."""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from sbmb.control.controllers import make_controller
from sbmb.control.plant_constants import PlantConstants
from sbmb.control.riding import GainSchedule, TurnLean
from sbmb.control.steer_servo import SteerServo
from sbmb.control.riding_design import RidingModel, closed_loop_eigenvalues, design_riding
from sbmb.core.messages import Measured, Setpoint
from sbmb.params import load_params


@pytest.fixture(scope="module")
def params():
    return load_params()


@pytest.fixture(scope="module")
def gains(params):
    return {"riding": design_riding(params)}


class LinearRide:
    """The design model at speed(t), the runtime controller at the loop rate, sampled exactly."""

    def __init__(self, params, gains, controller):
        self.model = RidingModel(params)
        self.ts = 1.0 / params.loop.rate_hz
        self.rows = self.model.runtime_rows()
        self.ctl = make_controller(controller, params, gains)
        self._cache = {}

    def _discrete(self, v):
        if v not in self._cache:
            A, B = self.model.matrices(v)
            big = np.zeros((6, 6))
            big[:4, :4], big[:4, 4:] = A, B
            E = expm(big * self.ts)
            self._cache[v] = E[:4, :4], E[:4, 4:]
        return self._cache[v]

    def run(self, duration_s, speed, lean0_deg=0.0, steer=lambda t: 0.0):
        z = np.zeros(4)
        z[0] = math.radians(lean0_deg)
        u = np.zeros(2)
        log = []
        for k in range(int(round(duration_s / self.ts))):
            t = k * self.ts
            v = speed(t) if callable(speed) else speed
            r = self.rows @ np.concatenate([z, u])
            sp = Setpoint(steer_rad=steer(t), speed_m_s=v)
            voltage, servo = self.ctl.step(Measured(lean_rad=r[0], lean_rate_rad_s=r[1], speed_m_s=v), sp,
                                           self.ts)
            u = np.array([voltage, sp.steer_rad if servo is None else servo])
            self.ctl.observe_applied(voltage, r[1], self.ts)
            log.append((t, r[0], r[2], voltage, u[1]))
            Ad, Bd = self._discrete(round(v, 6))
            z = Ad @ z + Bd @ u
        return np.array(log)  # t, lean, wheel speed, voltage, servo command


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def test_at_rest_with_the_bars_held_the_riding_model_is_the_reaction_wheel_pendulum(params):
    """v = 0 consistency: the lean and wheel rows are Spong's reaction-wheel pendulum with the standing
    model's gravity torque and roll inertia (without the wheel's spin inertia, which the standing model,
    after the thesis's eq. 5.7, keeps in It)."""
    c = PlantConstants(params)
    A, B = RidingModel(params).matrices(0.0)
    frame = c.inertia_total_kg_m2 - c.wheel_inertia_kg_m2
    kt_r = c.k_t_n_m_a / c.resistance_ohm
    # (lean, lean', w) of the pendulum: frame lean'' = M g l lean - tau, I2 (lean' + w)' = tau.
    a = c.gravity_torque_n_m / frame
    pend = np.array([[0, 1, 0], [a, 0, kt_r * c.k_e_v_s / frame],
                     [-a, 0, -kt_r * c.k_e_v_s * (1 / frame + 1 / c.wheel_inertia_kg_m2)]])
    ours = np.sort(np.linalg.eigvals(A[:3, :3]).real)
    np.testing.assert_allclose(ours, np.sort(np.linalg.eigvals(pend).real), rtol=1e-3)
    # and the same input: the voltage's effect on the lean momentum.
    assert B[1, 0] == pytest.approx(-kt_r, rel=1e-12)


def test_turn_lean_is_the_issues_formula_with_small_corrections(params):
    g = params.geometry
    turn = TurnLean(params)
    plain = math.cos(g.steer_axis_tilt_rad) / (params.bike.g_m_s2 * g.wheelbase_m)
    assert turn.per_v2 == pytest.approx(plain, rel=0.1)
    assert abs(turn.static) < 0.2  # trail: a small lean at standstill for a steer
    steer = math.radians(5)
    assert (math.tan(turn.lean_rad(2.0, steer))
            == pytest.approx((turn.static + 4 * turn.per_v2) * math.tan(steer)))


def test_closed_loop_eigenvalues_of_riding_lqr_from_0_to_3_m_s_are_stable(params, gains):
    """All stable; from 1 m/s, where the bars balance the bike, the slowest mode within 3.3 s. At
    standstill the design is riding-wheel's (the standing weights), whose slowest mode is the wheel's
    speed returning to rest (tens of seconds, as the standing lqr-fast's)."""
    riding = gains["riding"]
    speeds = np.linspace(0.0, 3.0, 31)  # table nodes and the interpolated speeds between them
    worst = [max(e.real) for e in closed_loop_eigenvalues(params, riding, speeds)]
    assert max(worst) < 0.0, list(zip(speeds, worst))
    assert max(w for v, w in zip(speeds, worst) if v >= 1.0) < -0.3, list(zip(speeds, worst))
    assert riding["lqr_discrete"][0][0][:3] == pytest.approx(riding["wheel_lqr_discrete"], rel=1e-9)


def test_at_standstill_the_servo_holds_the_bars(params, gains):
    table = gains["riding"]["lqr_discrete"]
    assert gains["riding"]["speeds_m_s"][0] == 0.0
    assert all(k == 0.0 for k in table[0][1])  # servo row at v = 0
    log = LinearRide(params, gains, "riding-lqr").run(8.0, 0.0, lean0_deg=3.0)
    assert np.max(np.abs(log[:, 4])) == 0.0
    assert abs(log[-1, 1]) < math.radians(0.02)  # the slowest pole (-0.52 /s) is the wheel speed decaying


@pytest.mark.parametrize("controller", ["riding-wheel", "riding-lqr"])
@pytest.mark.parametrize("speed", [0.0, 1.0, 2.0])
def test_recovers_from_a_lean_while_riding(params, gains, controller, speed):
    log = LinearRide(params, gains, controller).run(6.0, speed, lean0_deg=3.0)
    late = log[log[:, 0] > 4.0]
    assert np.max(np.abs(late[:, 1])) < math.radians(0.1)
    assert np.max(np.abs(log[:, 2])) < 0.5 * PlantConstants(params).free_run_speed_rad_s


def test_riding_lqr_uses_less_wheel_voltage_than_the_wheel_alone_at_speed(params, gains):
    for speed in (1.0, 2.0):
        wheel = rms(LinearRide(params, gains, "riding-wheel").run(4.0, speed, lean0_deg=2.0)[:, 3])
        lqr = rms(LinearRide(params, gains, "riding-lqr").run(4.0, speed, lean0_deg=2.0)[:, 3])
        assert lqr < 0.5 * wheel, (speed, lqr, wheel)


@pytest.mark.parametrize("controller", ["riding-wheel", "riding-lqr"])
def test_steady_turn_at_the_turn_lean_without_wheel_spin_up(params, gains, controller):
    """A turn command ramped in (as the RC app's L/R steps do): the bike settles at the steady-turn
    lean and the reaction wheel does not keep spinning up."""
    speed, steer = 1.0, math.radians(8.0)
    log = LinearRide(params, gains, controller).run(12.0, speed, steer=lambda t: steer * min(1.0, t / 2.0))
    late = log[log[:, 0] > 9.0]
    expected = TurnLean(params).lean_rad(speed, steer)
    assert expected > math.radians(2.0)
    np.testing.assert_allclose(late[:, 1], expected, atol=math.radians(0.3))
    assert np.max(np.abs(late[:, 2])) < 5.0
    assert np.max(np.abs(np.diff(late[:, 2]))) < 0.01  # wheel speed not drifting


def test_servo_command_stays_within_range_and_rate(params, gains):
    servo = SteerServo(params)
    ts = 1.0 / params.loop.rate_hz
    # Violent commands: the rider slams the steer from side to side beyond the range, at speed.
    log = LinearRide(params, gains, "riding-lqr").run(
        6.0, 1.5, lean0_deg=4.0, steer=lambda t: 2.0 if int(t / 0.7) % 2 else -2.0)
    commands = log[:, 4]
    assert np.max(commands) <= servo.max_rad + 1e-12 and np.min(commands) >= servo.min_rad - 1e-12
    steps = np.abs(np.diff(np.concatenate([[0.0], commands])))
    assert np.max(steps) <= servo.max_rate_rad_s * ts + 1e-12
    assert np.max(steps) > 0.5 * servo.max_rate_rad_s * ts  # it did need the limit


def test_one_controller_from_standstill_to_speed_without_a_transient(params, gains):
    """The speed ramps 0 -> 3 m/s and back to 0; the gains follow continuously, the bike stays upright and
    the commands never jump."""
    def speed(t):
        return 3.0 * min(t, 16.0 - t, 4.0) / 4.0 if t < 16.0 else 0.0

    log = LinearRide(params, gains, "riding-lqr").run(18.0, speed, lean0_deg=1.0)
    after = log[log[:, 0] > 2.0]
    assert np.max(np.abs(after[:, 1])) < math.radians(0.05)
    assert np.max(np.abs(np.diff(after[:, 3]))) < 0.05  # volts per period
    assert np.max(np.abs(np.diff(after[:, 4]))) < math.radians(0.2)


def test_gain_schedule_interpolates_linearly_and_clamps():
    schedule = GainSchedule([0.0, 1.0, 2.0], [[[0.0, 2.0]], [[1.0, 4.0]], [[3.0, 4.0]]])
    assert schedule.at(0.5) == [[0.5, 3.0]]
    assert schedule.at(1.0) == [[1.0, 4.0]]
    assert schedule.at(1.75) == [[2.5, 4.0]]
    assert schedule.at(-1.0) == [[0.0, 2.0]] and schedule.at(9.0) == [[3.0, 4.0]]


def test_the_turn_command_goes_through_two_lags_and_softens_the_turn_in(params, gains):
    """riding-lqr follows the rider's steer through two first-order lags of riding_turn_time_constant_s:
    a step starts with zero slope and has arrived within 8 time constants; a step turn at speed then
    costs a smaller peak wheel voltage than the same controller following the step as it comes."""
    tau = params.controller.riding_turn_time_constant_s
    assert tau > 0.0
    ts = 1.0 / params.loop.rate_hz
    ctl = make_controller("riding-lqr", params, gains)
    step = math.radians(10.0)
    path = [ctl._turn_command(step, ts) for _ in range(int(round(8 * tau / ts)))]
    assert path[0] < 0.01 * step and path[0] < path[1] - path[0]  # second order: it starts slowly
    assert path[-1] == pytest.approx(step, rel=0.01)
    assert all(b >= a for a, b in zip(path, path[1:])) and max(path) <= step  # no overshoot

    def peak_voltage(p):
        log = LinearRide(p, gains, "riding-lqr").run(3.0, 1.5, steer=lambda t: step if t > 0.5 else 0.0)
        return np.max(np.abs(log[:, 3]))

    unfiltered = params.replace(controller__riding_turn_time_constant_s=0.0)
    assert peak_voltage(params) < 0.8 * peak_voltage(unfiltered)
