"""The simulated bike read through the real driver over the emulated chip (`sbmb sim --imu emulated`)."""

import pytest

from sbmb.params import load_params
from sbmb.sim.board import SimBoard
from sbmb.sim.emulated_imu import use_emulated_imu
from sbmb.sim.hardware import ideal_hardware, ideal_timing


def test_driver_over_emulated_chip_reads_what_the_sensor_model_reports():
    """Ideal sensors, an ideal chip (no DLPF model) sampled at the loop rate: the model's own
    quantization and the chip + driver agree to the bit (on idealized hardware: no sbmb.sim.timing delays,
    the emulated chip keeps its own; an ideal driver, whose output does not depend on how the board cuts
    its steps, as the emulated chip's 1 ms steps and the model's 10 ms ones)."""
    params = ideal_hardware(load_params())
    modelled = SimBoard(params, lean_deg=4.0, ideal_sensors=True)
    emulated = SimBoard(params, lean_deg=4.0, ideal_sensors=True)
    use_emulated_imu(emulated, dlpf=False, sample_rate_hz=100)
    assert emulated.clock.now_us() == 0  # start-up ran on the boot clock
    for board in (modelled, emulated):
        board.wheel_motor.set_pwm(120)
    n_mag = 0
    for _ in range(30):
        for board in (modelled, emulated):
            board.clock.advance_us(10000)
        a, b = modelled.imu.read(), emulated.imu.read()
        assert b.acc == pytest.approx(a.acc, abs=1e-12)
        assert b.gyr == pytest.approx(a.gyr, abs=1e-12)
        if b.mag is not None:
            n_mag += 1
            assert b.mag == pytest.approx(a.mag, abs=0.15)
    assert n_mag >= 25
    assert abs(a.gyr[0]) > 0.01  # the bike is really moving


def test_faults_injected_into_the_emulated_chip_reach_the_driver():
    board = SimBoard(load_params())
    chip = use_emulated_imu(board)
    board.clock.advance_us(10000)
    board.imu.read()
    chip.oserror_every = 2
    board.clock.advance_us(10000)
    board.imu.read()
    assert board.imu.counters["io_recovered"] >= 1


def run(monkeypatch, imu, ideal_sensors=False, **chip_and_driver):
    import sbmb.sim.scenario as scenario

    monkeypatch.setattr(scenario, "use_emulated_imu",
                        lambda board: use_emulated_imu(board, **chip_and_driver))
    return scenario.simulate(ideal_timing(load_params()), scenario.Scenario(duration_s=6.0, imu=imu,
                                                              ideal_sensors=ideal_sensors)).metrics


def test_the_simulated_bike_balances_through_the_driver(monkeypatch):
    """`sbmb sim --imu emulated`: perfect sensors on an ideal chip read at the loop rate recover exactly as
    the model's samples do (the same settling; the paths' 1e-12 differences and the board's 1 ms steps
    behind the L293D grow in the closed loop to 0.024 % of the RMS voltage, where the controller's
    dead-zone compensation turns small changes of the voltage it wants into whole PWM steps; a delay or
    a scale error in the chip's path costs percents); the modelled chip (DLPF 184 Hz + the FIFO's two 200 Hz
    samples averaged:
    6.3 ms of delay the model's samples do not have) recovers as fast, at about 10 % more RMS voltage
    and a 0.1 deg larger steady lean (sbmb bench imu_read measures it per configuration)."""
    ideal_model = run(monkeypatch, "model", ideal_sensors=True)
    ideal_chip = run(monkeypatch, "emulated", ideal_sensors=True, dlpf=False, sample_rate_hz=100)
    assert ideal_chip["settling_time_s"] == pytest.approx(ideal_model["settling_time_s"], abs=1e-9)
    assert ideal_chip["rms_voltage_v"] == pytest.approx(ideal_model["rms_voltage_v"], rel=5e-4)
    assert ideal_chip["steady_lean_deg"] == pytest.approx(ideal_model["steady_lean_deg"], abs=0.005)
    model = run(monkeypatch, "model")
    modelled = run(monkeypatch, "emulated")
    assert modelled["recovered"] and modelled["stop_reason"] == "duration reached (6.0 s)"
    assert modelled["settling_time_s"] == pytest.approx(model["settling_time_s"], abs=0.05)
    assert modelled["steady_lean_deg"] == pytest.approx(model["steady_lean_deg"], abs=0.12)
    assert model["rms_voltage_v"] < modelled["rms_voltage_v"] < 1.15 * model["rms_voltage_v"]
