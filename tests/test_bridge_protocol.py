"""The bridge protocol codec against the shared vectors, resynchronisation, fuzzing, MicroPython."""

import json
import os
import random
from collections import Counter

import pytest

from micropython_runner import ROOT, run_micropython
from sbmb.hal.bridge import protocol as P

VECTORS_PATH = os.path.join(os.path.dirname(__file__), "..", "firmware", "arduino", "protocol_vectors.json")
VECTORS = json.load(open(VECTORS_PATH))


def test_crc_check_value():
    assert "%04x" % P.crc16(VECTORS["crc16"]["ascii"].encode()) == VECTORS["crc16"]["crc"]


@pytest.mark.parametrize("vector", VECTORS["valid"], ids=lambda v: v["name"])
def test_valid_vectors_decode_and_encode(vector):
    data = bytes.fromhex(vector["hex"])
    decoder = P.FrameDecoder()
    [(msg_type, seq, payload)] = decoder.feed(data)
    assert (msg_type, seq) == (vector["type"], vector["seq"])
    names = P.field_names(msg_type)
    fields = P.decode_payload(msg_type, payload)
    expected = tuple(bytes.fromhex(vector["fields"][n]) if msg_type == P.RC_BYTES else vector["fields"][n]
                     for n in names)
    assert fields == expected
    assert P.encode(msg_type, seq, *fields) == data


@pytest.mark.parametrize("vector", VECTORS["invalid"], ids=lambda v: v["name"])
def test_invalid_vectors_rejected(vector):
    decoder = P.FrameDecoder()
    frames = decoder.feed(bytes.fromhex(vector["hex"]))
    reject = vector["reject"]
    if reject in ("bad_crc", "bad_length"):
        assert frames == [] and getattr(decoder, reject) == 1
    elif reject == "incomplete":
        assert frames == [] and decoder.bad_crc == 0
    else:  # CRC-valid frame whose payload does not fit its type
        [(msg_type, _seq, payload)] = frames
        with pytest.raises(P.ProtocolError):
            P.decode_payload(msg_type, payload)


def test_stream_resynchronises_after_garbage_and_truncation():
    stream = VECTORS["stream"]
    decoder = P.FrameDecoder()
    data = bytes.fromhex(stream["hex"])
    found = []
    for i in range(len(data)):  # byte by byte, as a serial port may deliver it
        found.extend(decoder.feed(data[i:i + 1]))
    assert [P.encode_frame(t, s, p).hex() for t, s, p in found] == stream["frames"]
    assert decoder.bad_crc >= 2  # the truncated frame and the flipped one


def test_encode_refuses_out_of_range_values():
    with pytest.raises(P.ProtocolError, match="PWM"):
        P.set_outputs(0, 256, 0, 90)
    with pytest.raises(P.ProtocolError, match="servo"):
        P.set_outputs(0, 0, 0, 181)
    with pytest.raises(P.ProtocolError, match="SET_OUTPUTS payload must be 6 bytes, got 5"):
        P.decode_payload(P.SET_OUTPUTS, b"12345")


def test_sequence_gaps_counted_across_wrap():
    tracker = P.SeqTracker()
    for seq in (250, 251, 253, 255, 0, 4):
        tracker.see(seq)
    assert tracker.gaps == 1 + 1 + 3


def _flip_bits(rng, frame, n_bits):
    data = bytearray(frame)
    for i in rng.sample(range(len(data) * 8), n_bits):
        data[i // 8] ^= 1 << (i % 8)
    return bytes(data)


def _burst(rng, frame):
    """One burst error of up to 16 bits: a random 1-16 bit pattern (first and last bit set) at a random
    place."""
    length = rng.randint(1, 16)
    pattern = 1 if length == 1 else (1 << (length - 1)) | 1 | (rng.getrandbits(length) & ((1 << length) - 1))
    start = rng.randrange(len(frame) * 8 - length + 1)
    value = int.from_bytes(frame, "big") ^ (pattern << (len(frame) * 8 - start - length))
    return value.to_bytes(len(frame), "big")


def _random_valid(rng, seq):
    kind = rng.randrange(4)
    if kind == 0:
        return P.set_outputs(seq, rng.randint(-255, 255), rng.randint(-255, 255), rng.uniform(0, 180))
    if kind == 1:
        return P.encode(P.IMU, seq, rng.getrandbits(32), *[rng.randint(-32768, 32767) for _ in range(10)],
                        rng.randrange(256))
    if kind == 2:
        return P.encode(P.RC_BYTES, seq, bytes(rng.randrange(256) for _ in range(rng.randint(1, 16))))
    return P.encode(P.ARM, seq, rng.randrange(2))


def _fuzz(corrupt, n, seed):
    """n corrupted frames, each followed by a valid one, fed as one stream in random chunks.
    Returns (frames found that were not sent, valid frames missing)."""
    rng = random.Random(seed)
    decoder = P.FrameDecoder()
    sent, found = [], []
    for i in range(n):
        valid = _random_valid(rng, i & 0xFF)
        bad = corrupt(rng, valid)
        assert bad != valid
        sent.append(valid)
        data = bad + valid
        cut = rng.randrange(len(data) + 1)
        for chunk in (data[:cut], data[cut:]):
            found.extend(P.encode_frame(t, s, p) for t, s, p in decoder.feed(chunk))
    found.extend(P.encode_frame(t, s, p) for t, s, p in decoder.feed(bytes(P.MAX_FRAME)))
    sent_count, found_count = Counter(sent), Counter(found)
    return sum((found_count - sent_count).values()), sum((sent_count - found_count).values())


def _detectable(rng, frame):
    """Errors CRC-16/CCITT always detects: 1-3 flipped bits, or one burst of up to 16 bits."""
    if rng.random() < 0.5:
        return _flip_bits(rng, frame, rng.randint(1, 3))
    return _burst(rng, frame)


def _heavy(rng, frame):
    """Errors CRC-16 catches only with probability 1 - 2**-16: 4-8 flips, truncation, random bytes."""
    kind = rng.randrange(3)
    if kind == 0:
        return _flip_bits(rng, frame, rng.randint(4, 8))
    if kind == 1:
        return frame[:rng.randrange(1, len(frame))]
    return bytes([P.SYNC]) + bytes(rng.randrange(256) for _ in range(rng.randrange(1, 40)))


def test_fuzz_100k_detectable_errors_none_accepted_none_lost():
    assert _fuzz(_detectable, 100000, seed=6) == (0, 0)


def test_fuzz_100k_heavy_corruption_at_the_crc16_rate():
    """Beyond its guarantees a 16-bit check lets 1 in 65536 through: 100 000 frames expect ~1.5."""
    accepted, lost = _fuzz(_heavy, 100000, seed=7)
    assert accepted <= 6  # Poisson(1.5): P(> 6) < 0.1 %
    assert lost <= accepted  # a valid frame is lost only inside a falsely accepted one


def test_codec_under_micropython():
    script = """
import json
from sbmb.hal.bridge import protocol as P
v = json.load(open(%r))
out = []
for vec in v["valid"]:
    d = P.FrameDecoder()
    data = bytes.fromhex(vec["hex"])
    [(t, s, p)] = d.feed(data)
    f = P.decode_payload(t, p)
    assert P.encode(t, s, *f) == data
    out.append(t)
print(len(out), "%%04x" %% P.crc16(b"123456789"))
""" % os.path.relpath(VECTORS_PATH, ROOT)  # the script runs in the root
    assert run_micropython(script).split() == [str(len(VECTORS["valid"])), VECTORS["crc16"]["crc"]]


# --- the CRC's undetected 4-bit errors, exactly -------------------------------------------------------

def x_power_residues(n_bits):
    """x^i mod the CRC generator, i = 0 .. n_bits - 1 (an error in bit i from the codeword's end)."""
    out, v = [], 1
    for _ in range(n_bits):
        out.append(v)
        v <<= 1
        if v & 0x10000:
            v = (v ^ 0x11021) & 0xFFFF
    return out


def undetected_weight4(n_bits):
    """Weight-4 codewords: 4-bit error patterns the CRC cannot see (pairs of bit pairs with equal residue)."""
    r = x_power_residues(n_bits)
    pairs = Counter(r[i] ^ r[j] for i in range(n_bits) for j in range(i + 1, n_bits))
    return sum(c * (c - 1) // 2 for c in pairs.values()) // 3


def doc_crc_table():
    text = open(os.path.join(os.path.dirname(__file__), "..", "docs", "protocol.md")).read()
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 7 and cells[2].isdigit() and cells[1].isdigit():
            rows[int(cells[2])] = (int(cells[3]), int(cells[4]), float(cells[5]))
    return rows


def test_the_doc_gives_the_exact_4_bit_rate_for_every_frame_length():
    """The protocol doc once claimed 2^-16 for heavier corruption; for 4-bit errors it is 3.2e-5 to 3.5e-4."""
    from math import comb

    rows = doc_crc_table()
    lengths = {8 * (P.HEADER_LEN - 1 + P.CRC_LEN + (P.payload_length(t) or 0)) for t in P.FORMATS}
    lengths |= {8 * (P.HEADER_LEN - 1 + P.CRC_LEN + n) for n in (1, P.RC_MAX)}
    assert lengths == set(rows)
    for bits, (passed, patterns, rate) in rows.items():
        assert passed == undetected_weight4(bits) and patterns == comb(bits, 4)
        assert rate == pytest.approx(passed / patterns, rel=0.01)
    assert min(r[2] for r in rows.values()) > 2 ** -16  # every one worse than 2^-16


def test_brute_force_through_the_codec_agrees_for_the_shortest_frame():
    """Every 1-, 2- and 3-bit error of a HEARTBEAT codeword (LEN..CRC) is caught; of the 91390 4-bit
    errors exactly the counted 32 keep a valid CRC."""
    from itertools import combinations

    frame = bytearray(P.encode(P.HEARTBEAT, 7))
    body = frame[1:]
    n_bits = 8 * len(body)

    def crc_ok(flips):
        data = bytearray(body)
        for bit in flips:
            data[bit // 8] ^= 0x80 >> (bit % 8)
        return P.crc16(data[:-2]) == (data[-2] << 8) | data[-1]

    for weight in (1, 2, 3):
        assert not any(crc_ok(flips) for flips in combinations(range(n_bits), weight))
    assert sum(crc_ok(flips) for flips in combinations(range(n_bits), 4)) == undetected_weight4(n_bits) == 32
