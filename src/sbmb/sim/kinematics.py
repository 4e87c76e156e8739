"""What an IMU on the leaning frame truly senses (pure Python, MicroPython-safe)."""

import math


def body_kinematics(lean_rad, lean_rate_rad_s, lean_acc_rad_s2, height_m, g_m_s2, mag_field_ned_ut):
    """True (gyr, specific force, mag) in the body frame of an IMU at height_m above the contact line.

    The frame leans about the contact line (body x, heading north): the IMU sees gravity plus the
    tangential (height * lean'') and centripetal (height * lean'^2) acceleration of its circle:
        f_body = (0, h lean'' - g sin(lean), h lean'^2 - g cos(lean))
    """
    s, c = math.sin(lean_rad), math.cos(lean_rad)
    gyr = (lean_rate_rad_s, 0.0, 0.0)
    acc = (0.0, height_m * lean_acc_rad_s2 - g_m_s2 * s, height_m * lean_rate_rad_s ** 2 - g_m_s2 * c)
    mn, me, md = mag_field_ned_ut
    mag = (mn, c * me + s * md, -s * me + c * md)
    return gyr, acc, mag
