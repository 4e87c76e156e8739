#!/usr/bin/env python3
"""The wiring diagrams in docs/images/ drawn from the pins the code uses, so they cannot disagree with it:
the Pi board's from src/sbmb/data/boards/pi.toml ([i2c] bus, [imu] address, the motors' enable/in pins,
[steer_servo] pin, [bluetooth]), the bridge's from the Nano firmware's pin #defines and the timer
outputs it drives (firmware/arduino/sbmb_bridge).

    tools/wiring_diagram.py           write docs/images/wiring-pi.svg and wiring-bridge.svg
    tools/wiring_diagram.py --check   exit 1 when a diagram differs from what the pins draw
"""

import argparse
import os
import re
import sys
import tomllib
from xml.sax.saxutils import escape

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PI_BOARD = os.path.join(REPO, "src", "sbmb", "data", "boards", "pi.toml")
FIRMWARE = os.path.join(REPO, "firmware", "arduino", "sbmb_bridge")
IMAGES = os.path.join(REPO, "docs", "images")

# The Pi's 40-pin header: BCM GPIO -> physical pin
HEADER = {2: 3, 3: 5, 4: 7, 14: 8, 15: 10, 17: 11, 18: 12, 27: 13, 22: 15, 23: 16, 24: 18, 10: 19, 9: 21,
          25: 22, 11: 23, 8: 24, 7: 26, 0: 27, 1: 28, 5: 29, 6: 31, 12: 32, 13: 33, 19: 35, 16: 36, 26: 37,
          20: 38, 21: 40}
I2C_PINS = {1: (2, 3), 0: (0, 1)}      # /dev/i2c-N: (SDA, SCL) GPIOs
UART_PINS = (14, 15)                   # /dev/serial0 on the header: TXD, RXD
# ATmega328P (Nano): the pin each timer compare output drives
COMPARE_PINS = {"OCR0A": 6, "OCR0B": 5, "OCR1A": 9, "OCR1B": 10, "OCR2A": 11, "OCR2B": 3}
# The L293D's pins: channel 1 (EN1,2, 1A, 2A; outputs 1Y, 2Y) drives the wheel, channel 2 the drive motor
L293D = {"wheel": (("EN1,2", 1), ("1A", 2), ("2A", 7), ("1Y", 3), ("2Y", 6)),
         "drive": (("EN3,4", 9), ("3A", 10), ("4A", 15), ("3Y", 11), ("4Y", 14))}
SIGNAL = {"wheel": "#1f77b4", "drive": "#2ca02c", "servo": "#ff7f0e", "i2c": "#9467bd", "uart": "#8c564b",
          "power": "#d62728", "ground": "#333333", "link": "#17becf"}

PIN_H, TOP, BOX_PAD = 18, 34, 12  # a part in the second column sits half a pin lower: no wire runs along
                                  # another's row


class Box:
    """A part: a titled box with pins on its left and right sides (key -> label)."""

    def __init__(self, title, x, y, width, left=(), right=(), note=None):
        self.title, self.x, self.y, self.width = title, x, y, width
        self.left, self.right, self.note = list(left), list(right), note
        self.height = TOP + max(len(self.left), len(self.right), 1) * PIN_H + BOX_PAD

    def pin(self, key):
        """(x, y, side) of the pin `key`."""
        for side, pins, x in (("left", self.left, self.x), ("right", self.right, self.x + self.width)):
            for i, (k, _) in enumerate(pins):
                if k == key:
                    return x, self.y + TOP + i * PIN_H + PIN_H / 2, side
        raise KeyError("%s has no pin %r" % (self.title, key))

    def svg(self):
        out = ['<rect x="%g" y="%g" width="%g" height="%g" rx="6" class="box"/>'
               % (self.x, self.y, self.width, self.height),
               '<text x="%g" y="%g" class="title">%s</text>' % (self.x + self.width / 2, self.y + 20,
                                                                escape(self.title))]
        for side, pins in (("left", self.left), ("right", self.right)):
            for key, label in pins:
                x, y, _ = self.pin(key)
                anchor, dx = ("start", 8) if side == "left" else ("end", -8)
                out.append('<circle cx="%g" cy="%g" r="3" class="pin"/>' % (x, y))
                out.append('<text x="%g" y="%g" text-anchor="%s" class="label">%s</text>'
                           % (x + dx, y + 4, anchor, escape(label)))
        if self.note:
            out.append('<text x="%g" y="%g" class="note">%s</text>' % (self.x, self.y + self.height + 14,
                                                                     escape(self.note)))
        return out


def _wire(a, b, colour, lane):
    (x1, y1, s1), (x2, y2, s2) = a, b
    if s1 == s2:  # both on the same side: out, along, back
        xm = (max(x1, x2) if s1 == "right" else min(x1, x2)) + (1 if s1 == "right" else -1) * (16 + 7 * lane)
    else:
        xm = min(x1, x2) + 22 + 7 * lane
    return ('<path d="M%g %g H%g V%g H%g" stroke="%s" class="wire"/>' % (x1, y1, xm, y2, x2, colour))


def render(title, boxes, wires, notes, width):
    """The SVG text: boxes, wires ((box, key, box, key, kind) in lanes per kind order), notes below."""
    body, lanes = [], {}
    for b1, k1, b2, k2, kind in wires:  # lanes counted per channel between two columns of parts
        a, b = b1.pin(k1), b2.pin(k2)
        channel = (min(a[0], b[0]), max(a[0], b[0]), a[2] == b[2])
        lanes[channel] = lanes.get(channel, -1) + 1
        body.append(_wire(a, b, SIGNAL[kind], lanes[channel]))
    for box in boxes:
        body += box.svg()
    bottom = max(b.y + b.height + (20 if b.note else 0) for b in boxes) + 24
    for i, note in enumerate(notes):
        body.append('<text x="20" y="%g" class="note">%s</text>' % (bottom + i * 16, escape(note)))
    height = bottom + len(notes) * 16 + 10
    head = ['<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" viewBox="0 0 %d %d" '
            'font-family="Helvetica, Arial, sans-serif">' % (width, height, width, height),
            '<title>%s</title>' % escape(title),
            '<style>.box{fill:#f7f7f7;stroke:#444;stroke-width:1.2}.title{font-size:14px;font-weight:bold;'
            'text-anchor:middle}.label{font-size:11px}.note{font-size:11px;fill:#444}.pin{fill:#444}'
            '.wire{fill:none;stroke-width:2}</style>',
            '<rect width="100%" height="100%" fill="white"/>']
    return "\n".join(head + body + ["</svg>"]) + "\n"


def _gpio(bcm, what):
    return "pin %d  GPIO%d  %s" % (HEADER[bcm], bcm, what)


def pi_diagram(config):
    """The Pi board's wiring from its board file (parsed)."""
    i2c, imu = config["i2c"], config["imu"]
    sda, scl = I2C_PINS[i2c["bus"]]
    wheel, drive, servo, bt = config["wheel_motor"], config["drive_motor"], config["steer_servo"], \
        config.get("bluetooth", {})
    used = [(sda, "SDA"), (scl, "SCL"), (wheel["enable_pin"], "wheel EN (PWM)"),
            (wheel["in1_pin"], "wheel IN1"), (wheel["in2_pin"], "wheel IN2"),
            (drive["enable_pin"], "drive EN (PWM)"),
            (drive["in1_pin"], "drive IN1"), (drive["in2_pin"], "drive IN2"), (servo["pin"], "servo (PWM)")]
    if bt.get("enabled", False):
        used += [(UART_PINS[0], "TXD"), (UART_PINS[1], "RXD")]
    seen = {}
    for bcm, what in used:
        if bcm in seen:
            raise ValueError("pi.toml: GPIO%d used twice (%s, %s)" % (bcm, seen[bcm], what))
        seen[bcm] = what
    ad0_high = imu["address"] == 0x69
    pins = [("gpio%d" % b, _gpio(b, w)) for b, w in sorted(used, key=lambda u: HEADER[u[0]])]
    pins = [("3v3", "pin 1  3V3"), ("5v", "pin 2  5V"), ("gnd", "pin 6  GND")] + pins
    pi = Box("Raspberry Pi (header pin, BCM GPIO)", 20, 20, 310, right=pins)
    mpu = Box("MPU-9250 (I2C 0x%02X)" % imu["address"], 620, 20 + PIN_H / 2, 230,
              left=[("vcc", "VCC"), ("gnd", "GND"), ("sda", "SDA"), ("scl", "SCL"), ("ad0", "AD0")])
    l293 = Box("L293D", 620, mpu.y + mpu.height + 30, 300,
               left=[("vcc1", "VCC1 (16) logic 5 V"), ("gnd", "GND (4, 5, 12, 13)")]
               + [(name, "%s (%d)" % (name, n)) for name, n in L293D["wheel"][:3] + L293D["drive"][:3]],
               right=[(name, "%s (%d)" % (name, n)) for name, n in L293D["wheel"][3:] + L293D["drive"][3:]]
               + [("vcc2", "VCC2 (8) motor supply")])
    wheel_m = Box("reaction-wheel motor", 1010, l293.y + 2.5 * PIN_H, 190, left=[("a", "M+"), ("b", "M-")],
                  note="swapped: [wheel_motor] reverse")
    drive_m = Box("drive motor", 1010, wheel_m.y + 6 * PIN_H, 190, left=[("a", "M+"), ("b", "M-")],
                  note="swapped: [drive_motor] reverse")
    srv = Box("steering servo", 620, l293.y + l293.height + 30, 230,
              left=[("sig", "signal"), ("vcc", "+5-6 V (own supply)"), ("gnd", "GND")])
    boxes = [pi, mpu, l293, wheel_m, drive_m, srv]
    wires = [(pi, "3v3", mpu, "vcc", "power"), (pi, "gnd", mpu, "gnd", "ground"),
             (pi, "gpio%d" % sda, mpu, "sda", "i2c"), (pi, "gpio%d" % scl, mpu, "scl", "i2c"),
             (pi, "3v3" if ad0_high else "gnd", mpu, "ad0", "power" if ad0_high else "ground"),
             (pi, "5v", l293, "vcc1", "power"), (pi, "gnd", l293, "gnd", "ground")]
    for kind, motor, box in (("wheel", wheel, wheel_m), ("drive", drive, drive_m)):
        (en, _), (a, _), (b, _), (y1, _), (y2, _) = L293D[kind]
        wires += [(pi, "gpio%d" % motor["enable_pin"], l293, en, kind),
                  (pi, "gpio%d" % motor["in1_pin"], l293, a, kind),
                  (pi, "gpio%d" % motor["in2_pin"], l293, b, kind),
                  (l293, y1, box, "a", kind), (l293, y2, box, "b", kind)]
    wires += [(pi, "gpio%d" % servo["pin"], srv, "sig", "servo"), (pi, "gnd", srv, "gnd", "ground")]
    if bt.get("enabled", False):
        hc = Box("HC-05 (%d baud)" % bt.get("baud", 9600), 620, srv.y + srv.height + 30, 230,
                 left=[("vcc", "VCC 5 V"), ("gnd", "GND"), ("rxd", "RXD"), ("txd", "TXD")])
        boxes.append(hc)
        wires += [(pi, "5v", hc, "vcc", "power"), (pi, "gnd", hc, "gnd", "ground"),
                  (pi, "gpio%d" % UART_PINS[0], hc, "rxd", "uart"),
                  (pi, "gpio%d" % UART_PINS[1], hc, "txd", "uart")]
    notes = ["Drawn from src/sbmb/data/boards/pi.toml by tools/wiring_diagram.py: [i2c] bus %d, "
             "[imu] address 0x%02X (AD0 %s),"
             % (i2c["bus"], imu["address"], "to 3V3" if ad0_high else "to GND"),
             "the motors' enable_pin/in1_pin/in2_pin, [steer_servo] pin, [bluetooth] on the UART "
             "(/dev/serial0). Every ground is common:",
             "the Pi, the L293D, the servo's supply and the battery. VCC2 takes the motor battery "
             "(the bike's supply voltage).",
             "The MPU-9250 module's VCC is 3.3 V; the servo gets its own 5-6 V supply (it draws more "
             "than the Pi's 5 V pin can give)."]
    return render("sbmb: the Pi board's wiring", boxes, wires, notes, 1220)


def firmware_pins(folder):
    """{name: Nano pin} from the firmware's sources: the #defines, and the timer compare output that
    wheel_set, drive_set and servo_set_cdeg write."""
    text = ""
    for name in sorted(os.listdir(folder)):
        if name.endswith((".ino", ".cpp", ".h")):
            with open(os.path.join(folder, name), encoding="utf-8") as f:
                text += f.read() + "\n"
    defines = dict((k, int(v)) for k, v in re.findall(r"#define\s+(\w+)\s+(\d+)\b", text))
    pins = {k: defines[k] for k in ("WHEEL_IN1", "WHEEL_IN2", "DRIVE_IN3", "DRIVE_IN4", "HC05_RX_PIN",
                                     "HC05_TX_PIN")}
    for name, function in (("WHEEL_EN", "wheel_set"), ("DRIVE_EN", "drive_set"), ("SERVO", "servo_set_cdeg")):
        body = re.search(r"void\s+%s\s*\([^)]*\)\s*\{(.*?)\n\}" % function, text, re.S)
        register = re.findall(r"\b(OCR[012][AB])\s*=", body.group(1)) if body else []
        if len(set(register)) != 1:
            raise ValueError("%s: %s writes no single timer compare register" % (folder, function))
        pins[name] = COMPARE_PINS[register[0]]
    return pins


def bridge_diagram(pins):
    """The bridge board's wiring from the firmware's pins (firmware_pins)."""
    def d(n):
        return "D%d" % n
    used = [(pins["WHEEL_EN"], "wheel EN (PWM)"), (pins["WHEEL_IN1"], "wheel IN1"),
            (pins["WHEEL_IN2"], "wheel IN2"), (pins["DRIVE_EN"], "drive EN (PWM)"),
            (pins["DRIVE_IN3"], "drive IN3"), (pins["DRIVE_IN4"], "drive IN4"),
            (pins["SERVO"], "servo (Timer1)"), (pins["HC05_RX_PIN"], "RX from HC-05"),
            (pins["HC05_TX_PIN"], "TX to HC-05")]
    seen = {}
    for n, what in used:
        if n in seen:
            raise ValueError("firmware: D%d used twice (%s, %s)" % (n, seen[n], what))
        seen[n] = what
    right = [("3v3", "3V3"), ("5v", "5V"), ("gnd", "GND"), ("a4", "A4  SDA"), ("a5", "A5  SCL")]
    right += [(d(n), "%s  %s" % (d(n), w)) for n, w in sorted(used)]
    pi = Box("Raspberry Pi", 20, 20, 140, right=[("usb", "USB")])
    nano = Box("Arduino Nano (sbmb_bridge)", 230, 20, 250, left=[("usb", "USB (115200 baud)")], right=right)
    mpu = Box("MPU-9250 (I2C 0x68)", 740, 20 + PIN_H / 2, 230,
              left=[("vcc", "VCC"), ("gnd", "GND"), ("sda", "SDA"), ("scl", "SCL"), ("ad0", "AD0")])
    l293 = Box("L293D", 740, mpu.y + mpu.height + 30, 300,
               left=[("vcc1", "VCC1 (16) logic 5 V"), ("gnd", "GND (4, 5, 12, 13)")]
               + [(name, "%s (%d)" % (name, n)) for name, n in L293D["wheel"][:3] + L293D["drive"][:3]],
               right=[(name, "%s (%d)" % (name, n)) for name, n in L293D["wheel"][3:] + L293D["drive"][3:]]
               + [("vcc2", "VCC2 (8) motor supply")])
    wheel_m = Box("reaction-wheel motor", 1130, l293.y + 2.5 * PIN_H, 190, left=[("a", "M+"), ("b", "M-")],
                  note="swapped: [wheel_motor] reverse")
    drive_m = Box("drive motor", 1130, wheel_m.y + 6 * PIN_H, 190, left=[("a", "M+"), ("b", "M-")],
                  note="swapped: [drive_motor] reverse")
    srv = Box("steering servo", 740, l293.y + l293.height + 30, 230,
              left=[("sig", "signal"), ("vcc", "+5-6 V (own supply)"), ("gnd", "GND")])
    hc = Box("HC-05 (9600 baud)", 740, srv.y + srv.height + 30, 230,
             left=[("vcc", "VCC 5 V"), ("gnd", "GND"), ("rxd", "RXD (3.3 V: divider)"), ("txd", "TXD")])
    boxes = [pi, nano, mpu, l293, wheel_m, drive_m, srv, hc]
    wires = [(pi, "usb", nano, "usb", "link"),
             (nano, "3v3", mpu, "vcc", "power"), (nano, "gnd", mpu, "gnd", "ground"),
             (nano, "a4", mpu, "sda", "i2c"), (nano, "a5", mpu, "scl", "i2c"),
             (nano, "gnd", mpu, "ad0", "ground"),
             (nano, "5v", l293, "vcc1", "power"), (nano, "gnd", l293, "gnd", "ground")]
    for kind, en, a, b, box in (("wheel", "WHEEL_EN", "WHEEL_IN1", "WHEEL_IN2", wheel_m),
                                ("drive", "DRIVE_EN", "DRIVE_IN3", "DRIVE_IN4", drive_m)):
        (p_en, _), (p_a, _), (p_b, _), (y1, _), (y2, _) = L293D[kind]
        wires += [(nano, d(pins[en]), l293, p_en, kind), (nano, d(pins[a]), l293, p_a, kind),
                  (nano, d(pins[b]), l293, p_b, kind), (l293, y1, box, "a", kind), (l293, y2, box, "b", kind)]
    wires += [(nano, d(pins["SERVO"]), srv, "sig", "servo"), (nano, "gnd", srv, "gnd", "ground"),
              (nano, "5v", hc, "vcc", "power"), (nano, "gnd", hc, "gnd", "ground"),
              (nano, d(pins["HC05_TX_PIN"]), hc, "rxd", "uart"),
              (nano, d(pins["HC05_RX_PIN"]), hc, "txd", "uart")]
    notes = ["Drawn from firmware/arduino/sbmb_bridge by tools/wiring_diagram.py: the pin #defines and "
             "the timer outputs wheel_set, drive_set and servo_set_cdeg",
             "write (OCRnx -> the ATmega328P's pin). The firmware talks to the MPU-9250 at 0x68: AD0 to GND. "
             "Every ground is common; VCC2 takes the",
             "motor battery; the servo gets its own 5-6 V supply. The Nano's 5 V TX into the HC-05's 3.3 V "
             "RXD goes through a divider (1 k / 2 k)."]
    return render("sbmb: the bridge board's wiring", boxes, wires, notes, 1340)


def diagrams(pi_board=PI_BOARD, firmware=FIRMWARE):
    """{file name: SVG text} of every diagram."""
    with open(pi_board, "rb") as f:
        pi = tomllib.load(f)
    return {"wiring-pi.svg": pi_diagram(pi), "wiring-bridge.svg": bridge_diagram(firmware_pins(firmware))}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--check", action="store_true",
                        help="exit 1 when a diagram is not what the pins draw")
    args = parser.parse_args(argv)
    stale = []
    for name, text in diagrams().items():
        path = os.path.join(IMAGES, name)
        current = open(path, encoding="utf-8").read() if os.path.exists(path) else None
        if current == text:
            continue
        if args.check:
            stale.append(name)
        else:
            os.makedirs(IMAGES, exist_ok=True)
            with open(path, "w", encoding="utf-8") as f:
                f.write(text)
            print("wrote docs/images/%s" % name)
    for name in stale:
        print("docs/images/%s differs from the pins it is drawn from: run tools/wiring_diagram.py" % name,
              file=sys.stderr)
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
