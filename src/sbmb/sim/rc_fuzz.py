"""Random bytes on the RC link of a held bike, and the app's arm gesture between them.

A simulated bike held upright and still by hand for good (every pre-arm check passes), its RC link
(sbmb.hal.bluetooth over a simulated HC-05, sbmb.sim.rides.ScriptedPort) fed seeded random bytes: in
each loop period, with probability `silence` nothing, else a burst of 1 to `burst_max` bytes of any
value. After every `gesture_every` random bytes the app makes the arm gesture on an idle link (its S
resent every 0.1 s, X, X 0.3 s later), then disarms (x). `held_bike_fuzz` counts the arms the random
bytes made and those the gestures made; what a one-byte rule would have made is counted beside them
(the X bytes among the random ones, and XX pairs with nothing between).
"""

import random

from sbmb.assembly import assemble
from sbmb.control.controllers import make_controller
from sbmb.control.gains import gains_for_run
from sbmb.control.ride import RideControl
from sbmb.core.supervisor import ARMED
from sbmb.fusion.registry import make_bike_estimator
from sbmb.hal.bluetooth import RcLink, RcProtocol
from sbmb.sim.board import SimBoard
from sbmb.sim.rides import ScriptedPort

IDLE_S = 0.1  # the idle app resends S this often
GESTURE_GAP_S = 0.3  # between the gesture's two presses
SETTLE_S = 0.6  # idle after each disarm: still for arm_still_s again


def random_bursts(rng, count, start_s, period_s, silence=0.5, burst_max=32):
    """`count` random bytes from start_s on, one burst or silence per period: ([(t_s, bytes)], end_s)."""
    events, t_s, left = [], start_s, count
    while left > 0:
        t_s += period_s
        if rng.random() >= silence:
            n = min(left, rng.randrange(1, burst_max + 1))
            events.append((t_s, bytes(rng.randrange(256) for _ in range(n))))
            left -= n
    return events, t_s


def idle(start_s, seconds):
    """The idle app: S every IDLE_S from start_s for `seconds`."""
    return [(start_s + k * IDLE_S, b"S") for k in range(int(round(seconds / IDLE_S)))]


def gesture(start_s):
    """The app's arm gesture on an idle link from start_s, then x: (events, t_s of the second X, end_s)."""
    first = start_s + 3 * IDLE_S
    second = first + GESTURE_GAP_S
    events = idle(start_s, 3 * IDLE_S) + [(first, b"X")] + idle(first + IDLE_S, GESTURE_GAP_S - IDLE_S)
    events += [(second, b"X"), (second + IDLE_S, b"x")] + idle(second + 2 * IDLE_S, SETTLE_S)
    return events, second, second + 2 * IDLE_S + SETTLE_S


def timeline(seed, random_bytes, gesture_every, start_s, period_s, silence=0.5, burst_max=32):
    """Random bursts with a gesture after every `gesture_every` bytes: (events, [second X t_s], end_s)."""
    rng = random.Random(seed)
    events, seconds, t_s, left = idle(0.0, start_s), [], start_s, random_bytes
    while left > 0:
        n = min(left, gesture_every)
        burst, t_s = random_bursts(rng, n, t_s, period_s, silence, burst_max)
        made, second, t_s = gesture(t_s + period_s)
        events += burst + made
        seconds.append(second)
        left -= n
    return events, seconds, t_s


def one_byte_rule(events, second_xs):
    """What a parser without the gesture would make of the random bytes: X bytes (one-byte rule: each
    an arm request) and XX pairs with nothing between (the pair rule without timing)."""
    gesture_times = set()
    for second in second_xs:
        gesture_times.update((second - GESTURE_GAP_S, second))
    data = b"".join(d for t, d in events if t not in gesture_times)
    return data.count(b"X"), sum(1 for i in range(len(data) - 1) if data[i] == data[i + 1] == ord("X"))


def held_bike_fuzz(params, seed=0, random_bytes=20000, gesture_every=10000, silence=0.5, burst_max=32,
                   protocol_class=RcProtocol):
    """The run: a dict of counts (random_bytes, random_arms and their times, arms_per_million_bytes,
    gestures, gesture_arms, x_bytes, xx_pairs, periods, rc's arm_presses and unknown_bytes).
    `protocol_class`: the RC parser (another rule, to compare)."""
    gains = gains_for_run(params)
    board = SimBoard(params, hold_until_s=1e9)  # held upright and still by hand: nothing refuses an arm
    period_s = 1.0 / params.loop.rate_hz
    start_s = params.loop.calibration_s + SETTLE_S
    events, second_xs, end_s = timeline(seed, random_bytes, gesture_every, start_s, period_s, silence,
                                        burst_max)
    servo = params.steer_servo
    protocol = protocol_class(servo.min_angle_deg, servo.max_angle_deg, servo.centre_angle_deg)
    board.commands = RcLink(ScriptedPort(board.clock, events), board.clock, protocol)
    v_max, pwm_max = params.actuator.supply_voltage_v, params.actuator.pwm_max
    runner = assemble(params, board, make_controller("lqr-fast", params, gains),
                      make_bike_estimator("kalman2", params),
                      gains, ride=RideControl(board, params, v_max, pwm_max))
    sup = runner.supervisor
    arms, was = [], [sup.state]

    def step(t_us):
        going = runner.step(t_us)
        if sup.state == ARMED and was[0] != ARMED:
            arms.append(t_us * 1e-6)
        was[0] = sup.state
        return going

    try:
        runner.run_for(end_s + period_s, step=step)
    finally:
        runner.finish("fuzz done")
    by_gesture = [t for t in arms if any(s - period_s / 2 <= t <= s + 2 * period_s for s in second_xs)]
    x_bytes, xx_pairs = one_byte_rule(events, second_xs)
    random_arms = len(arms) - len(by_gesture)
    return {"seed": seed, "random_bytes": random_bytes, "random_arms": random_arms,
            "arms_per_million_bytes": random_arms * 1e6 / random_bytes, "gestures": len(second_xs),
            "gesture_arms": len(by_gesture), "x_bytes": x_bytes, "xx_pairs": xx_pairs,
            "periods": runner.stats.iterations, "arm_presses": protocol.arm_presses,
            "unknown_bytes": protocol.unknown_bytes, "silence": silence, "burst_max": burst_max,
            "random_arm_times_s": [round(t, 3) for t in arms if t not in by_gesture]}
