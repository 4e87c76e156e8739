"""The simulated H-bridge against the L293D datasheet and against a PWM-edge simulation."""

import math

import pytest

from sbmb.errors import ConfigError
from sbmb.params import load_params
from sbmb.control.actuator_model import (
    DATASHEET_CURRENT_A,
    PwmGenerator,
    chopper_mean_current,
    nano_frequencies_hz,
    pwm_generator,
)
from sbmb.sim.actuators import IdealDriver, motor_drivers
from sbmb.sim.pwm_edges import edge_mean_current

R_OHM, L_H = 6.0 / 0.9, 2.0e-3  # the thesis motor: 6 V / 0.9 A stall, inductance from bike.toml


@pytest.fixture(scope="module")
def params():
    return load_params()


def channel(params, **changes):
    p = params.replace(**{"actuator__" + k: v for k, v in changes.items()}) if changes else params
    wheel, _ = motor_drivers(p)
    return wheel


def settle(driver, pwm):
    """Commands pwm and lets the time pass until it is at the outputs."""
    driver.command(pwm)
    driver.advance(driver.actuation_time_s() - driver.t_s)
    driver.output(0.0, 7.4, 0.0)


def mean_current(driver, supply_v, back_emf_v):
    source_v, series_ohm = driver.output(0.0, supply_v, back_emf_v)
    return (source_v - back_emf_v) / (R_OHM + series_ohm)


def test_output_drop_at_the_datasheet_current(params):
    """Full on at 0.6 A: the motor gets the supply less the typical source (1.4 V) and sink (1.2 V)
    saturation voltages, 2.6 V in all."""
    wheel = channel(params)
    settle(wheel, params.actuator.pwm_max)
    supply = 7.4
    back_emf = supply - 2.6 - R_OHM * DATASHEET_CURRENT_A  # the speed at which 0.6 A flows
    assert mean_current(wheel, supply, back_emf) == pytest.approx(DATASHEET_CURRENT_A, abs=1e-9)
    assert wheel.applied_voltage_v == pytest.approx(supply - 2.6, abs=1e-9)
    # The datasheet's maxima (1.8 V each) make a worse bridge: 3.6 V at 0.6 A.
    worst = channel(params, high_side_drop_v=1.8, low_side_drop_v=1.8)
    settle(worst, params.actuator.pwm_max)
    back_emf = supply - 3.6 - R_OHM * DATASHEET_CURRENT_A
    assert mean_current(worst, supply, back_emf) == pytest.approx(DATASHEET_CURRENT_A, abs=1e-9)
    # Stalled at 6 V the motor draws 0.9 A on an ideal bridge; behind the L293D much less.
    assert mean_current(wheel, 6.0, 0.0) == pytest.approx((6.0 - 2.0) / (R_OHM + 1.0), abs=1e-9)


def test_clamp_diodes_at_the_datasheet_current(params):
    wheel = channel(params)
    chip = wheel.chip
    assert chip.clamp_diode_v(DATASHEET_CURRENT_A) == pytest.approx(1.3)
    assert (chip.high_side_drop_v(DATASHEET_CURRENT_A)
            + chip.low_side_drop_v(DATASHEET_CURRENT_A) == pytest.approx(2.6))


def test_overload_heats_the_die_to_shutdown_and_it_recovers(params):
    """A stalled motor on 8.4 V draws more than the 0.6 A continuous rating: the die heats (first order
    through 67 C/W) to the 160 C shutdown, the outputs turn off, and come back once it cooled to 130 C."""
    tau = 2.0
    wheel = channel(params, thermal_time_constant_s=tau)
    chip = wheel.chip
    settle(wheel, params.actuator.pwm_max)
    supply, dt = 8.4, 0.01
    currents, temps, t_off = [], [], None
    for k in range(2000):
        source_v, series_ohm = wheel.output(0.0, supply, 0.0)
        currents.append(source_v / (R_OHM + series_ohm))
        wheel.advance(dt)
        temps.append(chip.temperature_c)
        if chip.shut_down and t_off is None:
            t_off = (k + 1) * dt
    stall = currents[0]
    assert stall > chip.continuous_a and wheel.overload_s > 0.0
    power = chip.quiescent_w + stall * (2.0 + 2.0 * 0.5 * stall)  # both saturation drops at this current
    steady = chip.ambient_temp_c + chip.thermal_resistance_c_per_w * power
    assert steady > chip.shutdown_temp_c
    expected_t_off = -tau * math.log((steady - chip.shutdown_temp_c) / (steady - chip.ambient_temp_c))
    assert t_off == pytest.approx(expected_t_off, abs=2 * dt)
    assert chip.shutdowns >= 2  # it cycles: off, cooled, on, hot again
    off = [i for i, c in enumerate(currents) if c == 0.0]
    assert off and currents[off[0] - 1] == pytest.approx(stall)
    assert min(temps[off[0]:]) >= chip.recovery_temp_c - 1.0  # back on at 130 C, not lower
    assert max(temps) <= chip.shutdown_temp_c + 1.0


# --- the average model against the PWM edges --------------------------------------------------------

CASES = [(f, d, e, decay) for f in (490.196, 976.5625,
                                    7812.5) for d in (0.1, 0.35, 0.7, 0.9) for e in (-1.5, 0.0, 2.5)
         for decay in ("fast", "slow")]


@pytest.fixture(scope="module")
def edge_means(params):
    chip = channel(params).chip
    return {(f, d, e, decay): edge_mean_current(chip, d, f, e, 7.4, R_OHM, L_H,
                                                decay) for f, d, e, decay in CASES}


def test_average_model_matches_the_pwm_edges(params, edge_means):
    """The closed-form periodic average (continuous and discontinuous conduction) against the edges,
    through the driver as the board uses it (generator, duty, drops, decay)."""
    worst = 0.0
    for (f, d, e, decay), edge in edge_means.items():
        kind = "nano-fast" if f > 5000 or abs(f - 976.5625) < 1 else "nano-phase-correct"
        wheel = channel(params, pwm_generator=kind, pwm_frequency_hz=f, decay=decay)
        wheel.generator.duty = lambda pwm, d=d: d  # the exact duty of the edge run
        settle(wheel, 100)
        model = mean_current(wheel, 7.4, e)
        worst = max(worst, abs(model - edge))
        assert model == pytest.approx(edge, abs=2e-3 + 0.01 * abs(edge)), (f, d, e, decay)
    assert worst < 0.01


def test_pwm_frequency_changes_what_the_motor_gets(edge_means):
    """Fast decay (PWM on enable): at 490 Hz and 1 kHz the current stops in every period (a stalled
    motor gets less than 60 % of duty x supply / R); at 7.8 kHz it hardly stops and the clamp path's
    -(supply + 2 diodes) between pulses cancels most of them: at 35 % duty a quarter of the 1 kHz current.
    Slow decay (the low sides carry it between pulses, -1.9 V) keeps more of the low duties."""
    stalled = {f: edge_means[(f, 0.35, 0.0, "fast")] for f in (490.196, 976.5625, 7812.5)}
    naive = 0.35 * 7.4 / R_OHM
    assert stalled[490.196] > stalled[976.5625] > 4 * stalled[7812.5]
    assert stalled[490.196] < 0.6 * naive
    assert edge_means[(7812.5, 0.35, 0.0, "slow")] > 2.5 * stalled[7812.5]


def test_chopper_limits():
    on = dict(period_s=1e-3, on_v=5.4, on_ohm=R_OHM + 1.0, off_v=9.4, off_ohm=R_OHM + 1.0, inductance_h=L_H)
    assert chopper_mean_current(0.0, back_emf_v=0.0, **on) == (0.0, 0.0, 0.0)
    full = chopper_mean_current(1.0, back_emf_v=1.0, **on)
    assert full[0] == pytest.approx((5.4 - 1.0) / (R_OHM + 1.0)) and full[1] == 0.0
    assert chopper_mean_current(0.5, back_emf_v=6.0, **on) == (0.0, 0.0, 0.0)  # back-EMF above the pulse
    no_l = chopper_mean_current(0.3, back_emf_v=0.0, **dict(on, inductance_h=0.0))
    assert no_l[0] == pytest.approx(0.3 * 5.4 / (R_OHM + 1.0))


# --- PWM as the boards make it -------------------------------------------------------------------------

def test_pwm_resolution_of_each_generator():
    pi = PwmGenerator("pi-hardware", 1000.0, 255)
    assert pi.duty(128) == pytest.approx(round(128 / 255 * 1e6) // 100 * 100 / 1e6, abs=1e-4)
    assert pi.duty(255) == 1.0 and pi.duty(0) == 0.0
    gz = PwmGenerator("gpiozero", 3000.0, 255)  # 333 us period in whole microseconds
    assert gz.duty(1) == pytest.approx(1 / 333)
    fast = PwmGenerator("nano-fast", 7812.5, 255)
    assert (fast.duty(0), fast.duty(1), fast.duty(254), fast.duty(255)) == (0.0, 2 / 256, 255 / 256, 1.0)
    pc = PwmGenerator("nano-phase-correct", 490.196, 255)
    assert (pc.duty(1), pc.duty(255)) == (1 / 255, 1.0)


def test_nano_frequencies_are_the_timers():
    assert 7812.5 in nano_frequencies_hz("nano-fast") and 976.5625 in nano_frequencies_hz("nano-fast")
    assert any(abs(f - 490.196) < 1e-3 for f in nano_frequencies_hz("nano-phase-correct"))


@pytest.mark.parametrize("kind,hz,message", [
    ("nano-fast", 1000.0, "a nano-fast timer at 16 MHz makes 62500, 7812.5"),
    ("gpiozero", 20000.0, "lgpio's software PWM runs at 0.1 ... 10000 Hz"),
    ("pi-hardware", 100000.0, "fewer steps than pwm_max"),
])
def test_impossible_pwm_frequency_is_named(params, kind, hz, message):
    p = params.replace(actuator__pwm_generator=kind, actuator__pwm_frequency_hz=hz)
    with pytest.raises(ConfigError, match=r"actuator\.pwm_frequency_hz = %r: .*%s"
                       % (hz, message.replace(".", r"\."))):
        pwm_generator(p)


def test_new_duty_waits_for_the_next_period(params):
    wheel = channel(params)  # 1 kHz: periods start at 0.5 ms, 1.5 ms, ...
    wheel.advance(0.0102)
    wheel.command(100)
    assert wheel.actuation_time_s() == pytest.approx(0.0105)
    assert wheel.next_event_s == pytest.approx(0.0105)
    wheel.output(0.0, 7.4, 0.0)
    assert wheel.direction == 0  # not yet
    wheel.advance(0.0003)
    wheel.output(0.0, 7.4, 0.0)
    assert wheel.direction == 1 and wheel.duty == pytest.approx(wheel.generator.duty(100))


def test_dead_time_on_reversal_without_blocking(params):
    wheel = channel(params, dead_time_us=500.0)
    settle(wheel, 200)
    wheel.advance(0.004)
    t_command = wheel.t_s
    wheel.command(-200)  # returns at once; the outputs go off, then reverse
    assert wheel.t_s == t_command
    off_at = wheel.next_event_s
    reverse_at = wheel.actuation_time_s()
    assert reverse_at - off_at >= 500e-6 - 1e-12
    wheel.advance(off_at - wheel.t_s)
    wheel.output(0.0, 7.4, 0.0)
    assert wheel.direction == 0
    wheel.advance(reverse_at - wheel.t_s)
    wheel.output(0.0, 7.4, 0.0)
    assert wheel.direction == -1
    # Through zero there is no dead time: coasting already separated the two directions.
    settle(wheel, 0)
    settle(wheel, 150)
    assert wheel.direction == 1


def test_ideal_driver_is_the_old_behaviour():
    d = IdealDriver(255)
    d.command(51)
    assert d.output(0.3, 6.0) == (pytest.approx(1.2), 0.0)
    assert d.supply_current_a == pytest.approx(0.06)
    d.command(-255, delay_s=0.002)  # a link delay holds the old command
    assert d.output(0.0, 6.0)[0] == pytest.approx(1.2)
    d.advance(0.002)
    assert d.output(0.0, 6.0)[0] == pytest.approx(-6.0)


def test_the_board_gives_the_same_motion_however_time_is_cut(params):
    """The wheel run up, then reversed through the dead time, with the frame held: loop periods handed to
    the board whole or in 0.1 ms pieces end in the same state (the drivers' changes split the steps)."""
    from sbmb.sim.board import SimBoard
    from sbmb.sim.hardware import ideal_timing

    p = ideal_timing(params).replace(sim__plant="3state")
    speeds = []
    for step_us in (None, 100):
        board = SimBoard(p, ideal_sensors=True, hold_until_s=1e9)
        board.clock.max_step_us = step_us
        for k in range(20):
            board.wheel_motor.set_pwm(100 if k < 10 else -60)
            board.clock.sleep_until_us((k + 1) * 10000)
        speeds.append(board.plant.wheel_speed_rad_s)
    assert speeds[0] == pytest.approx(speeds[1], rel=1e-3)
