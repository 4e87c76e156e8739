"""A reference for the averaged H-bridge: the motor current integrated through every PWM edge.

Slow (pure Python, hundreds of steps per PWM period): for tests and `sbmb bench actuator`, never in a
simulation. The circuit is the winding (resistance, inductance, a back-EMF held constant) between the
L293D's outputs: during the pulse the supply less the source and sink saturation voltages, between
pulses the clamp path of the decay mode; the current stops at zero where only diodes would carry it on.
"""


def edge_mean_current(chip, duty, frequency_hz, back_emf_v, supply_v, resistance_ohm, inductance_h,
                      decay="fast", periods=30, steps=400):
    """Mean motor current [A] over the last 10 of `periods` PWM periods (midpoint steps, `steps` per
    period) of a channel of `chip` (sbmb.sim.actuators.L293DChip, for its drop functions)."""
    dt = 1.0 / frequency_hz / steps
    on_steps = int(round(duty * steps))

    def slope(i, on):
        if on:
            v = supply_v - chip.high_side_drop_v(i) - chip.low_side_drop_v(i)
        elif decay == "fast":
            v = -(supply_v + 2.0 * chip.clamp_diode_v(i))
        else:
            v = -(chip.low_side_drop_v(i) + chip.clamp_diode_v(i))
        return (v - resistance_ohm * i - back_emf_v) / inductance_h

    i, total, n = 0.0, 0.0, 0
    for p in range(periods):
        for k in range(steps):
            on = k < on_steps
            i_mid = max(0.0, i + 0.5 * dt * slope(i, on))
            i = max(0.0, i + dt * slope(i_mid, on))
            if p >= periods - 10:
                total += i
                n += 1
    return total / n
