"""The driver as the controller believes it: the wheel-speed estimate through the L293D and friction, the
state feedback's dead-zone compensation, and the ideal driver's behaviour unchanged."""

import math
import random

import pytest

from sbmb.control.driver_model import IdealDriverModel, L293DDriverModel, driver_model
from sbmb.control.plant_constants import PlantConstants
from sbmb.control.state_feedback import StateFeedback
from sbmb.control.wheel_speed import WheelSpeedEstimator
from sbmb.core.finite import clamp
from sbmb.core.messages import Measured, Setpoint
from sbmb.params import load_params
from sbmb.sim.actuators import motor_drivers
from sbmb.sim.board import SimBoard
from sbmb.sim.hardware import ideal_actuator

NO_FRICTION = {"motor__viscous_friction_n_m_s": 0.0, "motor__static_friction_n_m": 0.0}


@pytest.fixture(scope="module")
def shipped():
    return load_params()


def test_the_shipped_bike_believes_its_l293d_and_battery(shipped):
    model = driver_model(shipped)
    assert isinstance(model, L293DDriverModel)
    assert model.supply_v == pytest.approx(2 * 3.73)  # 2S at half charge, open circuit
    assert isinstance(driver_model(ideal_actuator(shipped)), IdealDriverModel)


def old_update(c, w_abs, voltage_v, lean_rate, dt):
    """The estimate before the driver and friction were modelled: I2 W' = k_t (U - k_e w) / R."""
    gain = c.k_t_n_m_a / (c.resistance_ohm * c.wheel_inertia_kg_m2)
    target = voltage_v / c.k_e_v_s + lean_rate
    return target + (w_abs - target) * math.exp(-gain * c.k_e_v_s * dt)


def test_ideal_driver_without_friction_is_the_old_controller_bit_for_bit(shipped):
    p = ideal_actuator(shipped).replace(**NO_FRICTION)
    c = PlantConstants(p)
    driver = driver_model(p)
    gains = (-107.5, -16.2, -0.964)
    controller = StateFeedback(gains, c.voltage_max_v, WheelSpeedEstimator(c, driver), driver)
    rng = random.Random(3)
    w_abs = 0.0
    for _ in range(500):
        lean, rate, target = rng.uniform(-0.1, 0.1), rng.uniform(-1.0, 1.0), rng.uniform(-0.02, 0.02)
        u, steer = controller.step(Measured(lean, rate), Setpoint(lean_rad=target), 0.01)
        w = w_abs - rate
        expected = clamp(-gains[0] * (lean - target) + -gains[1] * rate + -gains[2] * w, c.voltage_max_v)
        assert u == expected and steer is None  # exactly, not approximately
        applied = round(u / 6.0 * 255) * 6.0 / 255
        controller.observe_applied(applied, rate, 0.01)
        w_abs = old_update(c, w_abs, applied, rate, 0.01)
        assert controller.estimator.absolute_speed_rad_s == w_abs


@pytest.mark.parametrize("truth", ["friction", "l293d", "both"])
def test_old_estimate_drifts_where_the_new_one_does_not(shipped, truth):
    """The frame held, the wheel driven by small commands (the L293D's low-duty range) for 20 s: the
    old estimate (ideal driver, no friction) is off by more than a radian per second, the one that
    believes the configured driver and friction stays within 0.05 rad/s of the truth."""
    p = {"friction": ideal_actuator(shipped), "l293d": shipped.replace(**NO_FRICTION), "both": shipped}[truth]
    board = SimBoard(p, ideal_sensors=True, hold_until_s=1e9)
    old = WheelSpeedEstimator(PlantConstants(shipped.replace(**NO_FRICTION)))
    new = WheelSpeedEstimator(PlantConstants(p), driver_model(p))
    rng = random.Random(2)
    old_error = new_error = moved = 0.0
    for k in range(2000):
        if k % 50 == 0:
            pwm = rng.randint(-80, 80)
        board.wheel_motor.set_pwm(pwm)
        for est in (old, new):
            est.update(pwm * 6.0 / 255, 0.0, 0.01)
        board.clock.sleep_until_us((k + 1) * 10000)
        w = board.plant.wheel_speed_rad_s
        moved = max(moved, abs(w))
        old_error = max(old_error, abs(old.wheel_speed(0.0) - w))
        new_error = max(new_error, abs(new.wheel_speed(0.0) - w))
    assert moved > 0.3
    assert old_error > 1.0
    assert new_error < 0.05


def test_l293d_command_gives_the_current_the_voltage_asks_for(shipped):
    """The command for a wanted terminal voltage u, through the simulated L293D (its own channel: PWM
    generator, scheduling, drops) at the back-EMF of w, makes the motor draw (u - k_e w) / R within the
    PWM's resolution; u sent as it is gets a fraction of that at low voltages (the dead zone), and no
    braking at all from a spinning wheel (the outputs are off between pulses)."""
    c = PlantConstants(shipped)
    model = driver_model(shipped)

    def current(command_v, w):
        wheel, _ = motor_drivers(shipped)
        wheel.command(round(command_v / c.voltage_max_v * shipped.actuator.pwm_max))
        wheel.advance(wheel.actuation_time_s() - wheel.t_s)
        e = c.k_e_v_s * w
        source_v, series_ohm = wheel.output(0.0, model.supply_v, e)
        return (source_v - e) / (c.resistance_ohm + series_ohm)

    for w in (-40.0, -5.0, 0.0, 5.0, 40.0):
        for u in (-4.0, -1.0, -0.3, -0.1, 0.1, 0.3, 0.6, 1.0, 2.0, 4.0):
            wanted = (u - c.k_e_v_s * w) / c.resistance_ohm
            assert current(model.command_v(u, w), w) == pytest.approx(wanted, abs=0.005), (u, w)
    assert 0.0 < current(0.6, 0.0) < 0.3 * 0.6 / c.resistance_ohm
    assert current(0.1, 40.0) >= 0.0 > current(model.command_v(0.1, 40.0), 40.0)
    assert model.command_v(20.0, 0.0) == c.voltage_max_v and model.command_v(-20.0, 0.0) == -c.voltage_max_v
    assert model.command_v(0.0, 0.0) == 0.0
    assert math.isnan(model.command_v(float("nan"), 0.0))


def test_l293d_command_is_the_step_nearest_the_wanted_current_from_any_last_answer(shipped):
    """command_v's search (from the last answer, by the current's slope) ends on the whole step a scan
    of every step finds: of the last step whose mean current is at most the wanted one and the next, the
    nearer; the full command when even that gives less."""
    model = driver_model(shipped)
    c = PlantConstants(shipped)
    rng = random.Random(5)
    for _ in range(300):
        u, w = rng.uniform(-7.0, 7.0), rng.choice((0.0, rng.uniform(-60.0, 60.0)))
        model._last_step = rng.randrange(0, model.pwm_max + 1)
        model._slope = rng.choice((0.0, 1e-4, 0.003, 0.5))
        e = c.k_e_v_s * w
        wanted = (u - e) / c.resistance_ohm
        d = 1 if wanted > 0.0 else -1
        currents = [0.0] + [model._step_current(s, d, e) for s in range(1, model.pwm_max + 1)]
        lo = max(s for s in range(model.pwm_max + 1) if currents[s] <= d * wanted)
        if lo == model.pwm_max:
            expected = lo
        else:
            expected = lo if d * wanted - currents[lo] <= currents[lo + 1] - d * wanted else lo + 1
        assert model.command_v(u, w) == d * expected * c.voltage_max_v / model.pwm_max, (u, w)
    for huge in (1e307, -1e307, 1e308):  # a diverging controller: the full command, no overflow
        model._slope = 0.003
        assert model.command_v(huge, 1.0) == math.copysign(c.voltage_max_v, huge)



def test_l293d_source_after_command_v_is_a_fresh_models_bit_for_bit(shipped):
    """command_v keeps the period mean of its answer for source() at the same command and back-EMF (the
    wheel-speed estimate's question in that period): the same (source, series) as a model that never
    searched, also for another command or back-EMF, a zero command and a second question."""
    model, fresh = driver_model(shipped), driver_model(shipped)
    rng = random.Random(7)
    for _ in range(300):
        u, w = rng.uniform(-7.0, 7.0), rng.choice((0.0, -0.0, rng.uniform(-60.0, 60.0)))
        command = model.command_v(u, w)
        asked = rng.choice((command, command, 0.0, -command, command * 0.5))
        at = rng.choice((w, w, w + 1e-9))
        assert model.source(asked, at) == fresh.source(asked, at), (u, w, asked, at)
        assert model.source(asked, at) == fresh.source(asked, at)
    model.command_v(float("nan"), 1.0)
    assert model.source(3.0, 1.0) == fresh.source(3.0, 1.0)

def test_l293d_source_of_a_repeated_command_is_the_bridges_period_mean_bit_for_bit(shipped):
    """source() keeps a command's duty and circuit while the command repeats (the speed estimate asks
    one command at each Euler step's speed): each answer is the bridge's period_mean of that duty and
    back-EMF, for the wheel (with inductance) and the drive, across command changes and signed zeros."""
    from sbmb.control.drive import DriveConstants
    from sbmb.control.driver_model import drive_driver_model

    rng = random.Random(11)
    for model in (driver_model(shipped), drive_driver_model(shipped, DriveConstants(shipped))):
        def period_mean(command_v, w):
            back_emf = model.k_e_v_s * w
            pwm = command_v * model.pwm_max / model.voltage_max_v
            d = 1 if pwm > 0 else -1 if pwm < 0 else 0
            if not d:
                return back_emf + (model.resistance_ohm + 0.0) * 0.0, 0.0
            mean = model.bridge.period_mean(model.generator.duty(d * pwm), model.generator.period_s,
                                            d * back_emf, model.supply_v, model.resistance_ohm,
                                            model.inductance_h, model.decay)
            current = d * (mean[0] + mean[1])
            return back_emf + (model.resistance_ohm + mean[3]) * current, mean[3]

        for _ in range(60):
            command = rng.choice((0.0, -0.0, 6.0, -6.0, rng.uniform(-7.0, 7.0)))
            for _ in range(rng.randint(1, 12)):
                w = rng.choice((0.0, -0.0, rng.uniform(-60.0, 60.0)))
                assert model.source(command, w) == period_mean(command, w), (command, w)


def test_thesis_lqr_settles_behind_the_l293d(shipped):
    """The thesis-weight LQR from 2 deg on the shipped bike (L293D, battery, friction, timing, noisy IMU):
    upright within 0.3 deg at the end; the same gains believing an ideal, frictionless driver keep
    circling upright by degrees (what the controller did before the driver was modelled)."""
    from sbmb.control.gain_design import gains_for
    from sbmb.sim.envelope import arm_anywhere
    from sbmb.sim.scenario import Scenario, simulate

    gains = gains_for(shipped)

    def late_max_lean_deg(belief):
        s = Scenario(controller="lqr", lean_deg=2.0, duration_s=20.0, push_torque_n_m=0.0)
        r = simulate(arm_anywhere(belief), s, gains=gains, plant_params=shipped)
        assert not r.metrics["stop_reason"].startswith("fell")
        t, lean = r.recorder.column("t_s"), r.recorder.column("true_lean_deg")
        return max(abs(x) for ti, x in zip(t, lean) if ti >= t[-1] - 5.0)

    assert late_max_lean_deg(shipped) < 0.3
    assert late_max_lean_deg(ideal_actuator(shipped).replace(**NO_FRICTION)) > 1.0


def test_the_drives_believed_driver_gives_the_current_of_the_simulated_channel(shipped):
    """The drive motor on the L293D's other channel, as the speed estimate believes it: the mean current
    of a command at a forward speed is the simulated channel's (same generator, drops, supply), and the
    command it picks for a wanted voltage draws that voltage's current; at light load a small duty is not
    a small speed (the back-EMF rises to the pulse's voltage)."""
    from sbmb.control.drive import DriveConstants
    from sbmb.control.driver_model import drive_driver_model

    drive = DriveConstants(shipped)
    model = drive_driver_model(shipped, drive)
    assert isinstance(model, L293DDriverModel) and model.inductance_h == 0.0
    e_per_m_s = drive.k_v_s / drive.wheel_radius_m

    def simulated(command_v, v):
        _, channel = motor_drivers(shipped)
        channel.command(round(command_v / 6.0 * shipped.actuator.pwm_max))
        channel.advance(channel.actuation_time_s() - channel.t_s)
        source_v, series_ohm = channel.output(0.0, model.supply_v, e_per_m_s * v)
        return drive.current_a(source_v, series_ohm, v)

    checked = 0
    for v in (-1.0, 0.0, 0.5, 1.0, 2.0):
        for pwm in (-255, -40, 20, 43, 128, 255):  # whole PWM steps, as the loop commands
            u = pwm * 6.0 / shipped.actuator.pwm_max
            believed = drive.current_a(*model.source(u, v), v)
            assert believed == pytest.approx(simulated(u, v), abs=1e-9), (u, v)
            wanted = (u - e_per_m_s * v) / drive.resistance_ohm
            command = model.command_v(u, v)
            if abs(wanted) > 0.05 and abs(command) < 6.0:  # within what the bridge can give
                assert simulated(command, v) == pytest.approx(wanted, rel=0.05, abs=0.01), (u, v)
                checked += 1
    assert checked >= 10
    # 1 V asked (what an ideal bridge's 1/6 duty gives): the motor sees far more when running light
    top_v = max(v for v in (x * 0.01 for x in range(400)) if drive.current_a(*model.source(1.0, v), v) > 0.0)
    assert top_v * e_per_m_s > 4.0


def test_drive_acceleration_with_the_learned_force_is_the_two_step_formula():
    """The speed estimate's one-call acceleration (extra force per kg) gives exactly what acceleration
    minus extra x resisting_sign gives: the same operations, so CPython's results do not move a bit."""
    from sbmb.control.drive import DriveConstants

    drive = DriveConstants(load_params(None))
    for source_v, series_ohm, v, extra in ((3.0, 0.4, 0.3, 0.05), (-2.0, 0.1, -0.7, -0.2),
                                           (0.0, 0.0, 0.0, 0.0),
                                           (5.0, 1.2, 0.004, 1.5), (1.0, 0.3, -0.0, 0.0)):
        two_step = drive.acceleration(source_v, series_ohm, v) - extra * drive.resisting_sign(v)
        one_call = drive.acceleration(source_v, series_ohm, v, extra)
        assert one_call == two_step and math.copysign(1.0, one_call) == math.copysign(1.0, two_step)
        plain = ((drive.k_v_s * drive.current_a(source_v, series_ohm, v) / drive.wheel_radius_m
                  - drive.resisting_force_n(v)) / drive.effective_mass_kg)
        assert drive.acceleration(source_v, series_ohm, v) == plain
