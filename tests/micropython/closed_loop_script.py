# Runs the real-time core (the loop builder, loop, supervisor, balance step, estimators, controllers) on
# a pure-Python plant. Executed under MicroPython and CPython by test_core_under_micropython.py; prints one
# line per
# controller with the final state, so the two interpreters can be compared.
import math

from sbmb.assembly import assemble
from sbmb.control.pid import ThesisPID
from sbmb.control.plant_constants import PlantConstants
from sbmb.control.state_feedback import StateFeedback
from sbmb.control.wheel_speed import WheelSpeedEstimator
from sbmb.core.arming import ARM, SIM_TEST_STAND, Request
from sbmb.core.clock import VirtualClock
from sbmb.core.messages import ImuSample
from sbmb.fusion.complementary import ComplementaryFilter
from sbmb.fusion.kalman2 import Kalman2
from sbmb.sim.kinematics import lean_frame_motion
from sbmb.sim.plant import Plant


class Bag:
    def __init__(self, **kw):
        for k in kw:
            setattr(self, k, kw[k])


PARAMS = Bag(
    bike=Bag(l1_m=0.03, l2_m=0.04, m1_kg=0.5, m2_kg=0.1, m3_kg=0.08, i1_kg_m2=1e-4, i2_kg_m2=46.263e-4,
             i3_kg_m2=0.004, g_m_s2=9.81),
    motor=Bag(nominal_voltage_v=6.0, free_run_speed_rpm=1363.0, free_run_current_a=0.08, stall_current_a=0.9,
              stall_torque_kg_cm=0.8, torque_constant_from="back_emf", resistance_ohm=None, inductance_h=2e-3,
              viscous_friction_n_m_s=1.07e-5, static_friction_n_m=1.53e-3),
    actuator=Bag(supply_voltage_v=6.0, pwm_max=255),
    loop=Bag(rate_hz=100.0, calibration_s=0.5),
    imu=Bag(gyro_full_scale_dps=500, accel_full_scale_g=4),
    source="closed_loop_script.py",
)
GAINS = (-342.18, -37.379, -0.94072)  # lqr-fast at 100 Hz (sbmb model)


class Motor:
    def __init__(self, plant):
        self.plant = plant
        self.pwm = 0
        self.trace = None  # a list: every PWM set, in order

    def set_pwm(self, pwm):
        self.pwm = pwm
        if self.trace is not None:
            self.trace.append(pwm)
        self.plant.set_voltage(pwm * 6.0 / 255)

    def stop(self):
        self.set_pwm(0)


class Imu:
    def __init__(self, board):
        self.board = board

    def read(self):
        p = self.board.plant
        gyr, acc = lean_frame_motion(p.x[0], p.x[1], p.lean_acceleration(), 0.07, 9.81)
        bias = 0.0174533  # a 1 deg/s roll-gyro bias, calibrated away at start
        return ImuSample(self.board.clock.now_us() * 1e-6, (gyr[0] + bias, gyr[1], gyr[2]), acc, None)


class Board:
    simulated = True  # a pure-Python plant: the simulated test stand may arm it at its 4 deg

    def __init__(self, lean_deg):
        c = PlantConstants(PARAMS)
        self.plant = Plant(c, 3, 1000.0, (math.radians(lean_deg), 0.0, 0.0))
        self.plant.held = True
        self.clock = VirtualClock()
        self.clock.add_listener(self.advance)
        self.imu = Imu(self)
        self.wheel_motor = Motor(self.plant)
        self.wheel_encoder = None

    def advance(self, t0_us, t1_us):
        if t0_us >= 500000:
            self.plant.held = False
        self.plant.advance((t1_us - t0_us) * 1e-6)


def run(name, periods=550, trace=False):
    """`periods` loop periods; `trace`: a second line, "pwm" and the PWM of every period."""
    board = Board(4.0)
    if trace:
        board.wheel_motor.trace = []
    c = PlantConstants(PARAMS)
    if name == "pid":
        controller, estimator = ThesisPID(), ComplementaryFilter()
    else:
        wheel = WheelSpeedEstimator(c)
        controller, estimator = StateFeedback(GAINS, 6.0, wheel), Kalman2()
    # This IMU has no noise: held still it repeats its samples, which a stuck check would take for a fault.
    runner = assemble(PARAMS, board, controller, estimator, arming=SIM_TEST_STAND,
                      supervisor_overrides={"imu_stuck_samples": 0})
    runner.request(Request(ARM, "test stand", at_s=0.0))  # armed at release
    stats = runner.loop.run(runner.step, periods)
    x = board.plant.x
    print("%s %s %d %.9f %.9f %.9f %d"
          % (name, runner.supervisor.state, stats.iterations, math.degrees(x[0]), x[2],
             math.degrees(runner.balance.lean_rad), board.wheel_motor.pwm))
    if trace:
        print("pwm " + " ".join("%d" % p for p in board.wheel_motor.trace))


if __name__ == "__main__":  # test_gains_to_pwm_under_micropython imports its Board
    run("lqr-fast")
    run("pid")
