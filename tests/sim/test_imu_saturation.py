"""A saturated IMU is reported as saturated, never as a fall; a clipped accelerometer is not gravity."""


from sbmb.core.balance import BalanceLoop
from sbmb.core.clock import VirtualClock
from sbmb.core.messages import ACC_CLIPPED, ImuSample
from sbmb.core.supervisor import Supervisor
from sbmb.params import load_params
from sbmb.sim.scenario import Scenario, simulate


def test_a_push_that_saturates_the_gyro_stops_as_saturated_not_as_fell():
    """10 N m for 20 ms spins the frame past +-500 deg/s within one loop period: the gyro clips, its
    integral under-reads the lean, and the stop reason names the saturation (before: "fell: lean ...
    beyond the 25.0 deg limit"). A slower fall is cut by the capture region before the gyro clips."""
    params = load_params()
    result = simulate(params,
                      Scenario(duration_s=3.0, push_torque_n_m=10.0, push_at_s=1.0, push_duration_s=0.02))
    reason = result.metrics["stop_reason"]
    assert reason.startswith("sensor fault:") and "gyroscope saturated at its +-500 deg/s" in reason, reason
    assert "fell" not in reason


def test_a_milder_push_still_ends_as_a_fall():
    """Guards the test above: without saturation the same run is a fall."""
    result = simulate(load_params(), Scenario(duration_s=3.0, push_torque_n_m=0.5, push_at_s=1.0,
                                              push_duration_s=0.05))
    assert result.metrics["stop_reason"].startswith("fell")


class _Estimator:
    roll, gyro_bias = 0.0, (0.0, 0.0, 0.0)

    def __init__(self):
        self.acc_seen = []

    def update(self, gyr, acc, mag, dt, speed=None):
        self.acc_seen.append(acc)


class _Controller:
    wheel_speed_rad_s = 0.0

    def reset(self):
        pass

    def step(self, m, sp, dt):
        return 0.0, None

    def observe_applied(self, *args):
        pass


class _Motor:
    def set_pwm(self, pwm):
        pass

    def stop(self):
        pass


class _Board:
    def __init__(self, samples):
        self.samples = list(samples)
        self.wheel_motor = _Motor()
        self.wheel_encoder = None
        self.clock = VirtualClock()

        class Imu:
            def read(inner):
                return self.samples.pop(0)
        self.imu = Imu()


def test_the_loop_hands_a_clipped_accelerometer_to_the_estimator_as_missing():
    tilted = (0.0, 4 * 9.80665, 0.0)  # what a clipped +-4 g axis reads: not gravity
    samples = [ImuSample(0.01 * k, (0.0, 0.0, 0.0), (0.0, 0.0, -9.81)) for k in range(3)]
    samples.append(ImuSample(0.03, (0.0, 0.0, 0.0), tilted, None, ACC_CLIPPED))
    estimator = _Estimator()
    loop = BalanceLoop(_Board(samples), estimator, _Controller(), Supervisor(imu_stuck_samples=0),
                       6.0, calibration_s=0.0)
    for k in range(4):
        loop.step(10000 * k)
    assert estimator.acc_seen[:3] == [(0.0, 0.0, -9.81)] * 3 and estimator.acc_seen[3] is None
