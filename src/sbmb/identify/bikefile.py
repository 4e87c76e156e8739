"""IDENTIFIED.toml: the believed bike file with the identified values in place (offline).

The groups the fit separates (sbmb.identify.model) fix the bike's dynamics but not each mass, length
and inertia. The file reproduces them exactly with two values kept as believed, the scale no signal
can fix: the wheel's spin inertia I2 ([bike] i2_kg_m2: a disc one can weigh and measure) and the
winding's resistance R ([motor] resistance_ohm, or nominal voltage / stall current). The motor's one
constant k (k_t = k_e in SI units) and the friction follow:

    J = I2 / r,  M g l = a J,  k = g R I2,  b = D I2 - k^2 / R,  tau_d = s I2

(when D is below the back-EMF's braking k^2 / R of the believed R, no friction and the R that gives D:
R = D / (g^2 I2)). [bike]: the masses stay, the frame's centre-of-mass height l1_m gives M g l and the
frame's own inertia (i1_kg_m2 and i3_kg_m2 in their believed proportion) makes up J. [motor]:
resistance_ohm written out, the free-run point that gives k and the identified friction at the nominal
voltage (torque_constant_from = "back_emf": the datasheet's formula gives k back), the stall torque
k x stall current (so "stall_torque" gives it too).
[geometry]: the rear frame's height and roll inertia follow, so the riding model keeps matching [bike].
Every other line of the believed file is kept as it was; keys it left to the defaults are written out,
so the file is complete. Written atomically, and read back before it replaces anything.
"""

import json
import math
import os

from sbmb.atomic import write_text_atomic
from sbmb.control.plant_constants import KG_CM_TO_N_M, RPM_TO_RAD_S, PlantConstants
from sbmb.errors import ConfigError
from sbmb.params import DEFAULT_CONFIG, load_params

HEADER_BEGIN = "# ---- sbmb identify ----"
HEADER_END = "# ---- end of sbmb identify ----"
ROUND_TRIP_TOLERANCE = 1e-5  # relative: the file's groups against the identified ones


def identified_values(params, groups):
    """({(section, key): value} the file needs to reproduce `groups`, [notes]): I2 and R kept."""
    c = PlantConstants(params)
    b, m = params.bike, params.motor
    notes = []
    i2, r_ohm = c.wheel_inertia_kg_m2, c.resistance_ohm
    j = i2 / groups["wheel_to_lean_inertia"]
    torque = groups["lean_a_per_s2"] * j  # M g l [N m]
    gain, damping = groups["wheel_gain_rad_s2_per_v"], groups["wheel_damping_per_s"]
    viscous = i2 * (damping - gain * gain * r_ohm * i2)
    if viscous < 0.0:
        r_ohm = damping / (gain * gain * i2)
        viscous = 0.0
        notes.append("the damping is below the believed winding's back-EMF braking: resistance_ohm lowered "
                     "to %.5g ohm, no viscous friction" % r_ohm)
    k = gain * r_ohm * i2
    static = groups["static_friction_rad_s2"] * i2
    values = {}
    values.update(_bike_values(b, torque, j, notes))
    values.update(_motor_values(m, r_ohm, k, viscous, static))
    values.update(_geometry_values(params.geometry, torque / b.g_m_s2, j, notes))
    return values, notes


def _bike_values(b, torque_n_m, j, notes):
    """l1_m (and i1_kg_m2, i3_kg_m2) with the masses kept; the masses scaled when no height does it."""
    mu, total, l2 = b.m2_kg + b.m3_kg, b.m1_kg + b.m2_kg + b.m3_kg, b.l2_m
    moment = torque_n_m / b.g_m_s2  # M l [kg m]
    l1 = (moment - mu * l2) / total
    rest = j - b.m1_kg * l1 ** 2 - mu * (l1 + l2) ** 2 if l1 > 0.0 else -1.0
    scale = 1.0
    if rest < 0.0:
        # No height fits with these masses: keep their proportions, scale them, frame inertia zero:
        # total l^2 + (2 mu l2 - rho total) l + mu l2 (l2 - rho) = 0 with rho = J / (M l).
        rho = j / moment
        qb, qc = 2.0 * mu * l2 - rho * total, mu * l2 * (l2 - rho)
        l1 = (-qb + math.sqrt(max(qb * qb - 4.0 * total * qc, 0.0))) / (2.0 * total)
        scale = moment / (total * l1 + mu * l2)
        rest = 0.0
        notes.append("no centre-of-mass height matches with the believed masses: masses scaled by %.4g"
                     % scale)
    share = b.i1_kg_m2 / (b.i1_kg_m2 + b.i3_kg_m2) if b.i1_kg_m2 + b.i3_kg_m2 > 0.0 else 1.0
    values = {("bike", "l1_m"): l1, ("bike", "i1_kg_m2"): rest * share,
              ("bike", "i3_kg_m2"): rest * (1.0 - share)}
    if scale != 1.0:
        for key in ("m1_kg", "m2_kg", "m3_kg"):
            values[("bike", key)] = getattr(b, key) * scale
    return values


def _motor_values(m, r_ohm, k, viscous, static):
    """The motor's figures that give back R, k (k_t = k_e) and the friction."""
    u = m.nominal_voltage_v
    # where k i = b w + tau_d, U = R i + k w
    free_speed = (u - r_ohm * static / k) / (k + r_ohm * viscous / k)
    free_current = (viscous * free_speed + static) / k
    return {
        ("motor", "resistance_ohm"): r_ohm,
        ("motor", "free_run_speed_rpm"): free_speed / RPM_TO_RAD_S,
        ("motor", "free_run_current_a"): free_current,
        ("motor", "torque_constant_from"): "back_emf",
        ("motor", "stall_torque_kg_cm"): k * m.stall_current_a / KG_CM_TO_N_M,
        ("motor", "viscous_friction_n_m_s"): viscous,
        ("motor", "static_friction_n_m"): static,
    }


def _geometry_values(gm, moment_kg_m, j, notes):
    """The rear frame's height and roll inertia that make the locked riding model's gravity torque and
    roll inertia the identified ones (sbmb.control.riding_model.standing_consistency)."""
    m_r, m_b, m_h, m_f = (gm.rear_wheel_mass_kg, gm.rear_frame_mass_kg, gm.front_frame_mass_kg,
                          gm.front_wheel_mass_kg)
    z_b = ((-moment_kg_m + gm.rear_wheel_radius_m * m_r - gm.front_frame_z_m * m_h
            + gm.front_wheel_radius_m * m_f) / m_b)
    others = (gm.rear_wheel_ixx_kg_m2 + gm.front_frame_ixx_kg_m2 + gm.front_wheel_ixx_kg_m2
              + m_r * gm.rear_wheel_radius_m ** 2
              + m_h * gm.front_frame_z_m ** 2 + m_f * gm.front_wheel_radius_m ** 2)
    ixx_b = j - others - m_b * z_b ** 2
    if z_b >= 0.0 or ixx_b < 0.0:
        notes.append("[geometry] kept: no rear-frame height and roll inertia match the identified lean")
        return {}
    return {("geometry", "rear_frame_z_m"): z_b, ("geometry", "rear_frame_ixx_kg_m2"): ixx_b}


def format_value(value):
    """A TOML literal."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = "%.7g" % value
        return text if any(ch in text for ch in ".en") else text + ".0"
    if isinstance(value, str):
        return json.dumps(value)
    return "[" + ", ".join(format_value(v) for v in value) + "]"


def render(source_text, values, complete, header_lines, believed):
    """The believed file's text with `values` ({(section, key): value}) in place, every key of
    `complete` ({section: {key: value}}) present, `header_lines` on top (a previous one dropped)."""
    lines = _without_header(source_text.splitlines())
    sections = {}  # section -> index of its last line
    templates = {}  # (section, key) -> index of a commented-out "# key = ..." line
    section = None
    out = []
    seen = set()
    for line in lines:
        stripped = line.strip()
        if stripped.startswith("[") and stripped.endswith("]") and not stripped.startswith("[["):
            section = stripped[1:-1].strip()
        elif section is not None and "=" in stripped and not stripped.startswith("#"):
            key = stripped.split("=", 1)[0].strip()
            seen.add((section, key))
            if (section, key) in values:
                line = _replaced(line, key, values[(section, key)], believed.get((section, key)))
        elif section is not None and stripped.startswith("#") and "=" in stripped:
            templates.setdefault((section, stripped.lstrip("#").split("=", 1)[0].strip()), len(out))
        out.append(line)
        if section is not None and (stripped or section not in sections):
            sections[section] = len(out) - 1
    wanted = {sec: dict(keys) for sec, keys in complete.items()}
    for (sec, key), value in values.items():
        wanted.setdefault(sec, {})[key] = value
    inserts = []  # (index to insert after, line), a missing key after its template or its section's end
    additions = {}
    for sec, keys in wanted.items():
        for key, value in keys.items():
            if (sec, key) not in seen:
                note = "  # identified" if (sec, key) in values else ""
                line = "%s = %s%s" % (key, format_value(value), note)
                if (sec, key) in templates:
                    inserts.append((templates[(sec, key)], line))
                elif sec in sections:
                    inserts.append((sections[sec], line))
                else:
                    additions.setdefault(sec, []).append(line)
    for _, (at, line) in sorted(enumerate(inserts), key=lambda item: (-item[1][0], -item[0])):
        out.insert(at + 1, line)  # from the end, so the earlier places stay where they were
    for sec in wanted:
        if sec in additions:
            out += ["", "[%s]" % sec] + additions[sec]
    return "\n".join(header_lines + out) + "\n"


def _replaced(line, key, value, believed):
    head, _, rest = line.partition("=")
    comment = ""
    if "#" in rest:
        rest, comment = rest.split("#", 1)
        comment = comment.strip()
    was = " (believed %s)" % format_value(believed) if believed is not None else ""
    comment = "identified%s" % was + ("; " + comment if comment else "")
    return "%s= %s  # %s" % (head.rstrip() + " ", format_value(value), comment)


def _without_header(lines):
    if HEADER_BEGIN in lines and HEADER_END in lines:
        begin, end = lines.index(HEADER_BEGIN), lines.index(HEADER_END)
        if begin < end:
            return lines[:begin] + lines[end + 1:]
    return lines


def write_identified(path, params, groups, header_lines):
    """Writes IDENTIFIED.toml atomically after reading it back; returns (values written, notes)."""
    from sbmb.identify.model import GROUP_NAMES, groups_from_constants

    values, notes = identified_values(params, groups)
    source = params.source if os.path.exists(params.source) else DEFAULT_CONFIG
    with open(source) as f:
        text = f.read()
    data = params.as_dict()
    believed = {(s, k): data.get(s, {}).get(k) for s, k in values}
    text = render(text, values, data, [HEADER_BEGIN] + header_lines + notes_lines(notes) + [HEADER_END],
                  believed)

    def round_trip(tmp):
        back = groups_from_constants(PlantConstants(load_params(tmp)))
        for name in GROUP_NAMES:
            if abs(back[name] - groups[name]) > ROUND_TRIP_TOLERANCE * max(abs(groups[name]), 1e-9):
                raise ConfigError("%s: internal error, the written file gives %s = %r, not %r"
                                  % (path, name, back[name], groups[name]))

    try:
        write_text_atomic(path, text, check=round_trip)
    except OSError as exc:
        raise ConfigError("%s: cannot write the identified configuration: %s" % (path, exc)) from None
    return values, notes


def notes_lines(notes):
    return ["# note: " + n for n in notes]
