"""Checks that a bike configuration's inertias can come from the geometry it gives (offline).

The reaction wheel (mass m2) and its motor (m3) sit on the wheel's axis, l1 + l2 above the contact line:
a body there whose radius of gyration sqrt(I / m) exceeds that height would reach below the ground, so
I2 <= m2 (l1 + l2)^2 and I3 <= m3 (l1 + l2)^2 (the bound of a thin ring of that radius). A value above the
bound is not refused (a measurement on the bike settles it): it is a warning.
"""

import math

# (inertia key, mass key, what it is)
BOUNDED = (("i2_kg_m2", "m2_kg", "the reaction wheel"), ("i3_kg_m2", "m3_kg", "the wheel motor"))


def inertia_checks(params):
    """{inertia key: {value_kg_m2, mass_kg, bound_kg_m2, radius_of_gyration_m, height_m, plausible}} of
    the bounded inertias of [bike]."""
    b = params.bike
    height_m = b.l1_m + b.l2_m
    out = {}
    for inertia_key, mass_key, _ in BOUNDED:
        inertia, mass = getattr(b, inertia_key), getattr(b, mass_key)
        bound = mass * height_m ** 2
        out[inertia_key] = {"value_kg_m2": inertia, "mass_kg": mass, "bound_kg_m2": bound,
                            "radius_of_gyration_m": math.sqrt(inertia / mass), "height_m": height_m,
                            "plausible": inertia <= bound}
    return out


def inertia_warnings(params):
    """One line per inertia of [bike] above what its mass can have at the wheel axis's height."""
    checks = inertia_checks(params)
    lines = []
    for inertia_key, mass_key, what in BOUNDED:
        c = checks[inertia_key]
        if not c["plausible"]:
            lines.append("%s: [bike] %s = %.5g kg m^2 (%s) needs a radius of gyration of %.3f m for %s = "
                         "%.4g kg, more than the wheel axis's height above the contact line (l1 + l2 = %.3f "
                         "m): at most %.3g kg m^2; measure it on the bike"
                         % (params.source, inertia_key, c["value_kg_m2"], what,
                            c["radius_of_gyration_m"], mass_key, c["mass_kg"],
                            c["height_m"], c["bound_kg_m2"]))
    return lines
