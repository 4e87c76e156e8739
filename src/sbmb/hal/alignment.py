"""Axis alignment: which chip axis, with which sign, lies along each body axis (FRD).

Written as three strings, one per body axis x, y, z, e.g. ("-y", "-x", "-z"): body x = -chip y,
body y = -chip x, body z = -chip z. Only 90-degree mountings (signed permutations) are expressed this
way; the result must be a rotation (right-handed), not a mirror.
"""

from sbmb.errors import ConfigError

_AXES = "xyz"


def parse_alignment(spec, name="alignment"):
    """("-y", "-x", "-z") -> ((1, -1), (0, -1), (2, -1)): (chip axis index, sign) per body axis."""
    if isinstance(spec, str) or len(spec) != 3:
        raise ConfigError("%s: expected three entries like [\"+x\", \"-y\", \"-z\"], got %r" % (name, spec))
    result = []
    for body_axis, entry in zip(_AXES, spec):
        text = str(entry).strip().lower()
        sign = 1
        if text[:1] in ("+", "-"):
            sign = -1 if text[0] == "-" else 1
            text = text[1:]
        if len(text) != 1 or text not in _AXES:
            raise ConfigError("%s: body %s = %r is not one of +x, -x, +y, -y, +z, -z"
                              % (name, body_axis, entry))
        result.append((_AXES.index(text), sign))
    if sorted(i for i, _ in result) != [0, 1, 2]:
        raise ConfigError("%s: %r uses a chip axis twice; each of x, y, z must appear once" % (name, spec))
    if _determinant(result) != 1:
        raise ConfigError("%s: %r is a mirror image, not a rotation; flip the sign of one axis"
                          % (name, spec))
    return tuple(result)


def chip_to_body(alignment, v):
    """A chip-axes vector in the body frame: body[i] = sign * v[chip index] (alignment parsed)."""
    a = alignment
    return (a[0][1] * v[a[0][0]], a[1][1] * v[a[1][0]], a[2][1] * v[a[2][0]])


def body_to_chip(alignment, v):
    """The inverse of chip_to_body: a body-frame vector in the chip's axes."""
    out = [0.0, 0.0, 0.0]
    for i in range(3):
        index, sign = alignment[i]
        out[index] = sign * v[i]
    return (out[0], out[1], out[2])


def format_alignment(alignment):
    """((1, -1), (0, -1), (2, -1)) -> ["-y", "-x", "-z"]: the board file's form."""
    return ["%s%s" % ("+" if sign > 0 else "-", _AXES[index]) for index, sign in alignment]


def all_rotations():
    """The 24 right-handed 90-degree mountings (parsed), in a fixed order."""
    out = []
    for a in range(3):
        for b in range(3):
            for c in range(3):
                if len(set((a, b, c))) < 3:
                    continue
                for sa in (1, -1):
                    for sb in (1, -1):
                        for sc in (1, -1):
                            alignment = ((a, sa), (b, sb), (c, sc))
                            if _determinant(alignment) == 1:
                                out.append(alignment)
    return out


def compose(outer, inner):
    """The alignment `outer` applied after `inner`: body[i] = outer_sign * inner(chip)[outer_index]."""
    return tuple((inner[j][0], s * inner[j][1]) for j, s in outer)


def _determinant(alignment):
    m = [[0, 0, 0], [0, 0, 0], [0, 0, 0]]
    for row, (col, sign) in enumerate(alignment):
        m[row][col] = sign
    return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))
