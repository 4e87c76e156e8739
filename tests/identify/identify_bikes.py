"""The true bikes and the short experiments the identification tests share."""

from sbmb.identify.experiments import balance_experiment, drop_experiment, wheel_experiment
from sbmb.sim.hardware import IDEAL_ACTUATOR, IDEAL_TIMING

# A bike unlike the believed shipped one: centre of mass 33 % higher, frame inertia 25 % up, a 8-ohm
# winding, three times the viscous friction, 30 % more static friction; behind the shipped hardware
# (L293D, battery, the IMU's delays: sbmb.sim.hardware) ...
TRUE_CHANGES = {"bike__l1_m": 0.04, "bike__i3_kg_m2": 0.005, "motor__resistance_ohm": 8.0,
                "motor__viscous_friction_n_m_s": 3.2e-5, "motor__static_friction_n_m": 2.0e-3}
# ... and on idealized hardware, where the fit's model is the plant's: lossless driver, steady supply,
# no time spent (and the believed configuration says so).
IDEAL_HARDWARE = dict(IDEAL_ACTUATOR, **IDEAL_TIMING)


def short_experiments():
    """The experiments, short enough for tests: 42 s of held wheel, 18 s of balancing after settling."""
    return [wheel_experiment(spin_s=6.0, coast_s=8.0), balance_experiment(fit_s=12.0, validation_s=6.0)]


def no_encoder_experiments():
    """What a bike without an encoder runs, short: balancing (12 s PRBS, a 30 s sweep), a drop with the
    wheel free and one with it tied to the frame."""
    return [balance_experiment(fit_s=12.0, validation_s=6.0, sweep_s=30.0), drop_experiment(),
            drop_experiment(True)]
