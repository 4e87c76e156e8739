"""Recovery envelope of a controller: the largest lean from rest it brings back and holds.

A run from lean L counts as recovered when the bike did not fall, ends within 0.5 deg of upright, and
its steady lean (mean over the run's last fifth) is within `steady_limit_deg`, after holding for hold_s
(criterion "hold"); or merely did not fall within hold_s (criterion "survive", for controllers that
never settle, like the thesis PID). The supervisor's arming limit is lifted to just below its fall
limit here: the envelope measures the controller, not the arming policy.

The controller and its estimator are made from `params` (what the user believes), the simulated bike
from `plant_params` (the truth: its driver, battery and timing; default the same configuration), and
the physical limits are always the simulated bike's, with its real actuator.
"""

from sbmb.control.gain_design import gains_for
from sbmb.sim.hardware import ideal_hardware
from sbmb.sim.parallel import run_calls
from sbmb.sim.limits import dynamic_limit_deg, static_limit_deg
from sbmb.sim.scenario import Scenario, simulate

STEADY_LIMIT_DEG = 0.3


def arm_anywhere(params):
    """The configuration with the arming limit just below the fall limit."""
    return params.replace(supervisor__arm_max_lean_deg=0.999 * params.supervisor.fall_lean_deg)


def holds(params, controller, lean_deg, hold_s, ideal, seed=0, gains=None, estimator="kalman2",
          criterion="hold", plant_params=None):
    """(recovered?, metrics) for one run from lean_deg at rest, no push."""
    s = Scenario(controller=controller, estimator=estimator, lean_deg=lean_deg, duration_s=hold_s, seed=seed,
                 push_torque_n_m=0.0, ideal_sensors=ideal)
    m = simulate(arm_anywhere(params), s, gains=gains, plant_params=plant_params).metrics
    if criterion == "survive":
        return not m["stop_reason"].startswith("fell"), m
    ok = m["recovered"] and m["steady_lean_deg"] is not None and abs(m["steady_lean_deg"]) <= STEADY_LIMIT_DEG
    return ok, m


def max_recoverable_lean_deg(params, controller, hold_s, ideal, tolerance_deg=0.002, seed=0, gains=None,
                             estimator="kalman2", criterion="hold", plant_params=None):
    """Largest initial lean [deg] recovered (bisection); 0.0 when even 0.1 deg is not held."""
    gains = gains if gains is not None else gains_for(params)
    truth = plant_params or params
    lo = 0.1
    if not holds(params, controller, lo, hold_s, ideal, seed, gains, estimator, criterion, truth)[0]:
        return 0.0
    hi = min(1.05 * static_limit_deg(truth), 0.99 * params.supervisor.fall_lean_deg)
    while hi - lo > tolerance_deg:
        mid = 0.5 * (lo + hi)
        if holds(params, controller, mid, hold_s, ideal, seed, gains, estimator, criterion, truth)[0]:
            lo = mid
        else:
            hi = mid
    return lo


def envelope(params, controller, hold_s=60.0, tolerance_deg=0.002, seed=0, estimator="kalman2",
             plant_params=None, compare_ideal=False, jobs=None):
    """The controller's envelope on the simulated bike (ideal and noisy sensors) beside its physical
    limit, and beside the limit of its idealized twin (sim.hardware.ideal_hardware: lossless driver,
    supply that never sags, no time spent); compare_ideal: the controller's envelope there too. The
    independent searches run on `jobs` processes (sbmb.sim.parallel)."""
    gains = gains_for(params)
    truth = plant_params or params
    idealized = ideal_hardware(truth)
    search = (params, controller, hold_s)
    calls = [
        (max_recoverable_lean_deg, search + (True, tolerance_deg, seed, gains, estimator),
         {"plant_params": truth}),
        (max_recoverable_lean_deg, search + (False, tolerance_deg, seed, gains, estimator),
         {"plant_params": truth}),
        (holds, (params, controller, 5.0, min(hold_s, 10.0), False, seed, gains, estimator),
         {"plant_params": truth}),
    ]
    if compare_ideal:
        calls.append((max_recoverable_lean_deg, search + (False, tolerance_deg, seed, gains, estimator),
                      {"plant_params": idealized}))
    done = run_calls(calls, jobs)
    ideal, noisy, five = done[0], done[1], done[2][1]
    limit = dynamic_limit_deg(truth)
    result = {
        "controller": controller,
        "estimator": estimator,
        "hold_s": hold_s,
        "max_lean_deg": ideal,
        "max_lean_noisy_deg": noisy,
        "physical_limit_deg": limit,
        "static_limit_deg": static_limit_deg(truth),
        "ratio_to_physical_limit": ideal / limit,
        "ratio_noisy_to_physical_limit": noisy / limit,
        "driver": truth.actuator.driver,
        "believed_driver": params.actuator.driver,
        "supply": truth.battery.model,
    }
    if noisy > 0.0:
        m = holds(params, controller, noisy, hold_s, False, seed, gains, estimator, plant_params=truth)[1]
        result["steady_lean_noisy_deg"] = m["steady_lean_deg"]
        result["latency_ms"] = m["hardware"]["latency_ms"]
    result["settling_time_from_5deg_s"] = five["settling_time_s"]
    result["ideal_physical_limit_deg"] = dynamic_limit_deg(idealized)
    if compare_ideal:
        result["ideal_max_lean_noisy_deg"] = done[3]
    return result
