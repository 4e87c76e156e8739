"""The Pi <-> Nano bridge protocol codec (docs/protocol.md), version 2. MicroPython-safe.

Frame: SYNC(0xA5) LEN TYPE SEQ PAYLOAD[LEN] CRC16(hi, lo); CRC-16/CCITT-FALSE over LEN..PAYLOAD, sent
high byte first so that LEN..CRC is one CRC codeword (Hamming distance 4: every error of up to 3 bits,
every odd number of bits and every burst of up to 16 bits is caught; docs/protocol.md gives the exact
rate of 4-bit errors that pass).
`FrameDecoder` finds frames in a byte stream and resynchronises after garbage; `decode_payload`
turns a frame's payload into a tuple of fields and rejects unknown types and wrong lengths.
"""

import struct

SYNC = 0xA5
HEADER_LEN = 4  # SYNC, LEN, TYPE, SEQ
CRC_LEN = 2
MAX_PAYLOAD = 32
MAX_FRAME = HEADER_LEN + MAX_PAYLOAD + CRC_LEN

# Pi -> Nano
SET_OUTPUTS = 0x01
ARM = 0x02
HEARTBEAT = 0x03
GET_STATUS = 0x04
# Nano -> Pi
IMU = 0x81
STATUS = 0x82
RC_BYTES = 0x83
ERROR = 0x84

# ERROR codes (first payload byte; the second is a detail byte)
ERR_UNKNOWN_TYPE = 1  # detail: the type
ERR_BAD_LENGTH = 2  # detail: the type
ERR_BAD_VALUE = 3  # detail: index of the offending field
ERR_NOT_ARMED = 4  # detail: the type
ERR_LINK_TIMEOUT = 5  # detail: 0
ERR_IMU_FAULT = 6  # detail: Wire status code
ERR_IMU_REPAIRED = 7  # detail: the register found changed (the Nano restored the table)

# Flag bits in STATUS.flags
FLAG_ARMED = 0x01
FLAG_IMU_OK = 0x02
FLAG_MAG_OK = 0x04

# IMU.status bits
MAG_NEW = 0x01
MAG_OVERFLOW = 0x08
ACC_CLIPPED = 0x10
GYR_CLIPPED = 0x20

# type -> (struct format, field names); payload lengths follow from the formats.
FORMATS = {
    SET_OUTPUTS: ("<hhH", ("wheel_pwm", "drive_pwm", "servo_cdeg")),
    ARM: ("<B", ("armed",)),
    HEARTBEAT: ("<", ()),
    GET_STATUS: ("<", ()),
    IMU: ("<Ihhhhhhhhhh" + "B", ("t_us", "acc_x", "acc_y", "acc_z", "temp", "gyr_x", "gyr_y", "gyr_z",
                                   "mag_x", "mag_y", "mag_z", "status")),
    STATUS: ("<BBBBBBBB" + "HHHHHHHH" + "BHHH",
             ("fw_major", "fw_minor", "flags", "reset_cause", "who_am_i", "asa_x", "asa_y", "asa_z",
              "rx_ok", "rx_bad_crc", "rx_bad_length", "rx_unknown", "rx_seq_gaps", "link_timeouts",
              "i2c_errors", "imu_missed", "accel_range_g", "gyro_range_dps", "rc_dropped", "imu_repairs")),
    ERROR: ("<BB", ("code", "detail")),
}
RC_MAX = 16  # RC_BYTES carries 1..16 raw bytes from the HC-05

NAMES = {SET_OUTPUTS: "SET_OUTPUTS", ARM: "ARM", HEARTBEAT: "HEARTBEAT", GET_STATUS: "GET_STATUS",
         IMU: "IMU", STATUS: "STATUS", RC_BYTES: "RC_BYTES", ERROR: "ERROR"}

PWM_MAX = 255
SERVO_CDEG_MAX = 18000


class ProtocolError(ValueError):
    """A payload does not match its message type (names the type and what was expected)."""


def _crc_table():
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
        table.append(crc)
    return tuple(table)


_CRC_TABLE = _crc_table()


def crc16(data, crc=0xFFFF):
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor)."""
    table = _CRC_TABLE
    for byte in data:
        crc = ((crc << 8) & 0xFFFF) ^ table[(crc >> 8) ^ byte]
    return crc


def payload_length(msg_type):
    """The fixed payload length of a known type, or None for RC_BYTES (1..16) and unknown types."""
    fmt = FORMATS.get(msg_type)
    if fmt is None:
        return None
    return struct.calcsize(fmt[0])


def encode_frame(msg_type, seq, payload=b""):
    """Bytes of one frame (no check of the payload against the type: see `encode`)."""
    n = len(payload)
    if n > MAX_PAYLOAD:
        raise ProtocolError("payload of %d bytes exceeds the %d-byte maximum" % (n, MAX_PAYLOAD))
    body = bytes((n, msg_type & 0xFF, seq & 0xFF)) + bytes(payload)
    crc = crc16(body)
    return bytes((SYNC,)) + body + bytes((crc >> 8, crc & 0xFF))


def encode(msg_type, seq, *fields):
    """Frame a message from its fields (in the order of FORMATS[msg_type][1])."""
    if msg_type == RC_BYTES:
        data = bytes(fields[0])
        if not 1 <= len(data) <= RC_MAX:
            raise ProtocolError("RC_BYTES carries 1..%d bytes, got %d" % (RC_MAX, len(data)))
        return encode_frame(msg_type, seq, data)
    fmt = FORMATS.get(msg_type)
    if fmt is None:
        raise ProtocolError("unknown message type 0x%02x" % msg_type)
    if len(fields) != len(fmt[1]):
        raise ProtocolError("%s needs %d fields %r, got %d"
                            % (NAMES[msg_type], len(fmt[1]), fmt[1], len(fields)))
    return encode_frame(msg_type, seq, struct.pack(fmt[0], *fields))


def set_outputs(seq, wheel_pwm, drive_pwm, servo_deg):
    """SET_OUTPUTS frame; PWM in -255..255, servo angle in degrees 0..180 (sent in 0.01 deg)."""
    wheel = int(wheel_pwm)
    drive = int(drive_pwm)
    cdeg = int(round(servo_deg * 100.0))
    if not -PWM_MAX <= wheel <= PWM_MAX or not -PWM_MAX <= drive <= PWM_MAX:
        raise ProtocolError("PWM must be within -255..255, got wheel %d drive %d" % (wheel, drive))
    if not 0 <= cdeg <= SERVO_CDEG_MAX:
        raise ProtocolError("servo angle must be within 0..180 deg, got %r" % servo_deg)
    return encode(SET_OUTPUTS, seq, wheel, drive, cdeg)


def decode_payload(msg_type, payload):
    """Fields of a payload as a tuple; RC_BYTES gives (bytes,). Raises ProtocolError."""
    if msg_type == RC_BYTES:
        if not 1 <= len(payload) <= RC_MAX:
            raise ProtocolError("RC_BYTES payload must be 1..%d bytes, got %d" % (RC_MAX, len(payload)))
        return (bytes(payload),)
    fmt = FORMATS.get(msg_type)
    if fmt is None:
        raise ProtocolError("unknown message type 0x%02x" % msg_type)
    expected = struct.calcsize(fmt[0])
    if len(payload) != expected:
        raise ProtocolError("%s payload must be %d bytes, got %d" % (NAMES[msg_type], expected, len(payload)))
    return struct.unpack(fmt[0], bytes(payload))


def field_names(msg_type):
    if msg_type == RC_BYTES:
        return ("data",)
    return FORMATS[msg_type][1]


class FrameDecoder:
    """Finds CRC-valid frames in a byte stream.

    `feed(data)` returns a list of (type, seq, payload) for complete valid frames. On a bad length or
    CRC it drops only the sync byte and rescans the buffered bytes, so a frame that follows garbage or a
    truncated frame is still found. Counters: `frames`, `bad_crc`, `bad_length`, `skipped` (bytes
    discarded while hunting for SYNC).
    """

    def __init__(self):
        self._buf = bytearray()
        self.frames = 0
        self.bad_crc = 0
        self.bad_length = 0
        self.skipped = 0

    def reset(self):
        """Forget a partial frame (after a reconnect)."""
        self._buf = bytearray()

    def feed(self, data):
        self._buf.extend(data)
        out = []
        buf = self._buf
        while True:
            start = buf.find(bytes((SYNC,)))
            if start < 0:
                self.skipped += len(buf)
                buf = bytearray()
                break
            if start:
                self.skipped += start
                buf = buf[start:]
            if len(buf) < 2:
                break
            n = buf[1]
            if n > MAX_PAYLOAD:
                self.bad_length += 1
                buf = buf[1:]
                continue
            total = HEADER_LEN + n + CRC_LEN
            if len(buf) < total:
                break
            crc = (buf[total - 2] << 8) | buf[total - 1]
            if crc16(memoryview(buf)[1:total - 2]) != crc:
                self.bad_crc += 1
                buf = buf[1:]
                continue
            out.append((buf[2], buf[3], bytes(buf[HEADER_LEN:HEADER_LEN + n])))
            self.frames += 1
            buf = buf[total:]
        self._buf = buf
        return out


class SeqTracker:
    """Counts gaps in an 8-bit sequence: `gaps` = frames missing between consecutive received ones."""

    def __init__(self):
        self.last = None
        self.gaps = 0

    def reset(self):
        self.last = None

    def see(self, seq):
        if self.last is not None:
            missing = (seq - self.last - 1) & 0xFF
            self.gaps += missing
        self.last = seq
