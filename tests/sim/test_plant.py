import math

import pytest

from sbmb.control.model import derivatives_3state, derivatives_4state, rk4_step
from sbmb.control.plant_constants import PlantConstants
from sbmb.params import load_params
from sbmb.sim.plant import Plant


@pytest.fixture(scope="module")
def c():
    return PlantConstants(load_params())


def generic_rk4(c, x, u, h, steps, push=0.0):
    def f(x):
        d = derivatives_3state(c, x, u)
        extra = push / c.lean_inertia_kg_m2
        return (d[0], d[1] + extra, d[2] - extra)

    for _ in range(steps):
        x = rk4_step(f, x, h)
    return x


@pytest.mark.parametrize("push", [0.0, 0.05])
def test_written_out_rk4_is_the_model(c, push):
    plant = Plant(c, 3, 1000.0, (0.05, -0.1, 3.0))
    plant.set_voltage(2.5)
    if push:
        plant.push(push, 1.0)
    plant.advance(0.01)
    expected = generic_rk4(c, (0.05, -0.1, 3.0), 2.5, 0.001, 10, push)
    assert plant.x == pytest.approx(expected, rel=1e-13, abs=1e-15)


def test_rk4_at_1_khz_is_converged(c):
    fine, coarse = Plant(c, 3, 16000.0, (0.1, 0, 0)), Plant(c, 3, 1000.0, (0.1, 0, 0))
    for p in (fine, coarse):
        p.set_voltage(1.0)
        for _ in range(50):
            p.advance(0.01)
    assert coarse.x == pytest.approx(fine.x, rel=1e-7)


def rk4_4state(c, x, source_v, series_ohm, h, steps):
    """Classic RK4 on control.model.derivatives_4state (fine steps: the reference)."""
    for _ in range(steps):
        x = rk4_step(lambda x: derivatives_4state(c, x, source_v, series_ohm), x, h)
    return x


def test_four_state_steps_are_not_bound_to_the_electrical_pole(c):
    """1 ms steps, 3.3 L/R (explicit RK4 diverges beyond 2.8): it falls; the current settles to
    (U - k_e w) / R, never NaN."""
    plant = Plant(c, 4, 1000.0)
    assert plant.max_dt_s * c.resistance_ohm / c.inductance_h > 2.8
    plant.set_voltage(6.0)
    for _ in range(300):
        plant.advance(0.01)
    assert all(math.isfinite(v) for v in plant.x)
    assert plant.x[3] == pytest.approx((6.0 - c.k_e_v_s * plant.x[2]) / c.resistance_ohm, abs=1e-3)


def test_winding_current_is_the_closed_form_exponential(c):
    """The wheel tied to the frame (w = 0): L i' = U - R i, so i = U / R (1 - exp(-t R / L)) exactly,
    whatever the step."""
    plant = Plant(c, 4, 1000.0, (0.0, 0.0, 0.0, 0.0))
    plant.wheel_locked = True
    plant.set_wheel_drive(5.0, 0.5)
    r = c.resistance_ohm + 0.5
    for t in (0.0001, 0.0004, 0.0011, 0.003):
        plant.x, plant.t_s = (0.0, 0.0, 0.0, 0.0), 0.0
        plant.advance(t)
        assert plant.x[3] == pytest.approx(5.0 / r * (1.0 - math.exp(-t * r / c.inductance_h)), rel=1e-12)


def test_four_state_at_1_ms_follows_fine_rk4_through_voltage_steps(c):
    """A source stepping every 1.3 ms between -6 and 6 V (the PWM updates' worst case) for 0.5 s: the
    1 ms steps stay within 1e-6 rad of lean, 5e-5 rad/s of wheel speed and 2e-5 A of RK4 at 2 us (about
    5x what they differ by: the decaying current's torque is applied at each step's start instead of
    over its L/R = 0.3 ms); a winding solved by RK4 at 1 ms diverges."""
    import random

    rnd = random.Random(1)
    plant = Plant(c, 4, 1000.0, (0.02, 0.0, 1.0, 0.0))
    x = plant.x
    for _ in range(385):
        u, series = rnd.uniform(-6.0, 6.0), rnd.choice([0.0, 0.4])
        plant.set_wheel_drive(u, series)
        plant.advance(0.0013)
        x = rk4_4state(c, x, u, series, 0.0013 / 650, 650)
    assert plant.x[0] == pytest.approx(x[0], abs=1e-6)
    assert plant.x[2] == pytest.approx(x[2], abs=5e-5)
    assert plant.x[3] == pytest.approx(x[3], abs=2e-5)


def test_four_state_free_run_speed_is_the_datasheet_one(c):
    """With the default friction, the unloaded wheel (frame held) runs at 1363 rpm at 6 V."""
    plant = Plant(c, 4, 1000.0)
    plant.held = True
    plant.set_voltage(6.0)
    for _ in range(150):
        plant.advance(1.0)
    assert plant.x[0] == 0.0 and plant.x[1] == 0.0
    assert plant.x[2] * 60 / (2 * math.pi) == pytest.approx(1363.0, rel=0.01)
    assert plant.x[3] == pytest.approx(0.08, rel=0.02)


def test_push_is_an_angular_impulse(c):
    plant = Plant(c, 3, 1000.0)
    plant.push(0.1, 0.01)
    plant.advance(0.01)
    assert plant.x[1] == pytest.approx(0.1 * 0.01 / c.lean_inertia_kg_m2, rel=1e-3)


def test_four_state_fast_path_is_the_model_equations():
    """The written-out 4-state step (frame free) against the same scheme on control.model's
    derivatives_4state (Plant._split_step, which the held, locked and pushed frame use)."""
    p = load_params().replace(sim__plant="4state")
    c = PlantConstants(p)
    plant = Plant(c, 4, 1000.0, (0.05, -0.2, 3.0, 0.1))
    plant.set_wheel_drive(4.0, 0.7)
    plant.advance(0.02)
    generic = Plant(c, 4, 1000.0)
    generic.set_wheel_drive(4.0, 0.7)
    x = (0.05, -0.2, 3.0, 0.1)
    for _ in range(20):
        x = generic._split_step(x, 0.001)
    assert plant.x == pytest.approx(x, abs=1e-12)
    # and both are the model: fine RK4 on derivatives_4state from the same state
    assert plant.x == pytest.approx(rk4_4state(c, (0.05, -0.2, 3.0, 0.1), 4.0, 0.7, 2e-6, 10000), abs=5e-7)


@pytest.mark.parametrize("n_states", [3, 4])
def test_a_wheel_tied_to_the_frame_falls_with_the_whole_bikes_inertia(c, n_states):
    """Motor off, the wheel locked: the bike one rigid body, lean'' = M g l sin(lean) / It; the wheel
    free (3 states, no current: the wheel keeps its absolute speed), lean'' = M g l sin(lean) / (It - I2)."""
    locked, free = Plant(c, n_states, 1000.0,
                         (0.01,) + (0.0,) * (n_states - 1)), Plant(c, 3, 1000.0, (0.01, 0.0, 0.0))
    locked.wheel_locked = True
    for plant, inertia in ((locked, c.inertia_total_kg_m2), (free, c.lean_inertia_kg_m2)):
        rate_s = math.sqrt(c.gravity_torque_n_m / inertia)
        plant.set_wheel_drive(0.0, 1e9)  # open terminals: no current
        plant.advance(0.2)
        # small leans: sin = lean
        assert plant.x[0] == pytest.approx(0.01 * math.cosh(rate_s * 0.2), rel=2e-4)
    assert locked.x[2] == 0.0 and locked.truth()["wheel_speed_rad_s"] == 0.0
    assert free.x[2] == pytest.approx(-free.x[1], rel=1e-6)  # the frame turns about the still wheel
