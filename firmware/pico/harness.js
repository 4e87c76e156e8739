// The emulated Raspberry Pi Pico for `sbmb pico sim`: MicroPython (rp2 port) in rp2040js with a littlefs
// image, driven in lockstep by the Python side (sbmb.sim.pico_harness) over stdin/stdout lines.
//
// usage: node harness.js FIRMWARE.bin FS.img BOOTROM.bin
// Commands (stdin, one per line):
//   watch N...      the GPIO pins reported after each step
//   step US         run the RP2040 for US microseconds of its clock; answered with
//                   "at T_US CYCLES PIN..." (PIN: N:h, N:l, N:z (not an output) or N:p:DUTY:PERIOD_US,
//                   a PWM pin)
//   uart N HEX      bytes into UARTn's RX (the HC-05's TX)
//   scratch N VALUE WATCHDOG SCRATCHn := VALUE (the emulated test stand's requests, sbmb.pico.runtime)
//   quit
// Lines the Python side gets while a step runs (every one carries the emulated time):
//   usb HEX T_US    what the Pico wrote to its USB serial
//   uart N HEX T_US what the Pico wrote on UARTn
//   c BUS ADDR MODE T_US   an I2C address phase (MODE 0 write, 1 read): answered "1" (ACK) or "0" (NACK)
//   w BUS ADDR HEX T_US    the bytes of an I2C write, sent before the next transfer or at its stop
//   r BUS ADDR T_US        one I2C byte read: answered with its value
//   wdt T_US        the watchdog fired: the chip is held in reset from then on (every pin released)
'use strict';
const fs = require('fs');
const path = require('path');
const { Simulator, USBCDC, ConsoleLogger, LogLevel } = require('rp2040js');
const FUNCTION_PWM = 4; // GPIO function select values (RP2040 datasheet 2.19.2)
const FUNCTION_SIO = 5;

const [firmwarePath, imagePath, bootromPath] = process.argv.slice(2);
const CLOCK_HZ = 125e6;
const NANOS_PER_CYCLE = 1e9 / CLOCK_HZ;
const FS_OFFSET = 0xa0000; // where MicroPython's RPI_PICO build keeps its filesystem
const R_TX_EMPTY = 1 << 4; // I2C raw interrupt status bit (RP2040 datasheet 4.3.17)

const sim = new Simulator();
const mcu = sim.rp2040;
mcu.loadBootrom(new Uint32Array(new Uint8Array(fs.readFileSync(bootromPath || path.join(__dirname,
  'rp2040-bootrom-b1.bin'))).buffer));
mcu.logger = new ConsoleLogger(LogLevel.Error);
mcu.flash.set(new Uint8Array(fs.readFileSync(firmwarePath)), 0);
mcu.flash.set(new Uint8Array(fs.readFileSync(imagePath)), FS_OFFSET);

function out(line) {
  fs.writeSync(1, line + '\n');
}

const stdinBuf = Buffer.alloc(65536);
let pending = '';
function readLine() {
  for (;;) {
    const nl = pending.indexOf('\n');
    if (nl >= 0) {
      const line = pending.slice(0, nl);
      pending = pending.slice(nl + 1);
      return line;
    }
    let n;
    try {
      n = fs.readSync(0, stdinBuf, 0, stdinBuf.length, null);
    } catch (err) {
      if (err.code === 'EAGAIN') continue;
      throw err;
    }
    if (n === 0) process.exit(0);
    pending += stdinBuf.toString('latin1', 0, n);
  }
}

const nowUs = () => mcu.clock.nanos / 1000;
const hex = (bytes) => Buffer.from(bytes).toString('hex');

const cdc = new USBCDC(mcu.usbCtrl);
cdc.onSerialData = (data) => {
  if (data.length) out('usb ' + hex(data) + ' ' + nowUs().toFixed(3));
};

// UART: rp2040js raises the TX interrupt again on every check, so once the firmware enables it (MicroPython's
// machine.UART does) clearing it never sticks and the core runs the handler forever. On the PL011 the TX
// interrupt is raised when the FIFO drains through its trigger level and stays clear after UARTICR until the
// next drain: here a written byte leaves at once, so each write to UARTDR raises it, nothing else does.
const UARTDR = 0x0;
const UART_TXINTR = 1 << 5;
mcu.uart.forEach((uart, n) => {
  uart.onByte = (value) =>
    out('uart ' + n + ' ' + value.toString(16).padStart(2, '0') + ' ' + nowUs().toFixed(3));
  uart.interruptStatus &= ~UART_TXINTR;
  uart.checkInterrupts = function checkInterrupts() {
    this.rp2040.setInterrupt(this.irq, !!(this.interruptStatus & this.interruptMask));
  };
  const write = uart.writeUint32.bind(uart);
  uart.writeUint32 = (offset, value) => {
    write(offset, value);
    if (offset === UARTDR) {
      uart.interruptStatus |= UART_TXINTR;
      uart.checkInterrupts();
    }
  };
});

// GPIO pads: rp2040js reads a pin's input only from what the outside last set (setInputValue), so a pin
// the chip releases reads low even with its pull-up on. On the RP2040 the input sees the pad (datasheet
// 2.19.4): the chip's own level where it drives the pin, else the pull-up or pull-down that is on, else
// whatever the outside holds there (the bus keeper's last level with both pulls on). It matters on the I2C
// lines: MicroPython's read_mem ends a NACKed register write with a zero-length write, which the rp2 port
// bit-bangs (SoftI2C: the hardware block cannot send one) and which waits for the released SCL to read high
// (clock stretching) up to the I2C timeout; on the bike the pull-ups make that wait a few microseconds.
// Nothing outside drives a pin in this harness (the I2C devices answer transfers, not pin levels).
for (const pin of mcu.gpio) {
  let outside = false;
  Object.defineProperty(pin, 'rawInputValue', {
    get() {
      if (pin.outputEnable) return pin.outputValue;
      if (pin.pullupEnabled !== pin.pulldownEnabled) return pin.pullupEnabled;
      return outside;
    },
    set(value) {
      outside = value;
    },
  });
}

// I2C: the address phase and each read byte ask the Python side; written bytes are sent in one line.
mcu.i2c.forEach((i2c, bus) => {
  let address = null;
  let written = [];
  const flush = () => {
    if (address !== null && written.length) {
      out('w ' + bus + ' ' + address + ' ' + hex(written) + ' ' + nowUs().toFixed(3));
    }
    written = [];
  };
  i2c.onStart = () => {
    flush();
    i2c.completeStart();
  };
  i2c.onConnect = (addr, mode) => {
    flush();
    address = addr;
    out('c ' + bus + ' ' + addr + ' ' + mode + ' ' + nowUs().toFixed(3));
    const ack = readLine().trim() === '1';
    i2c.completeConnect(ack);
    // A NACK aborts the transfer and flushes the TX FIFO: on the chip TX_EMPTY is then set, which the SDK
    // waits for before it reads the abort (rp2040js leaves it clear: the transfer would time out instead).
    if (!ack) i2c.setInterrupts(R_TX_EMPTY);
  };
  i2c.onWriteByte = (value) => {
    written.push(value);
    i2c.completeWrite(true);
  };
  i2c.onReadByte = () => {
    out('r ' + bus + ' ' + address + ' ' + nowUs().toFixed(3));
    i2c.completeRead(Number(readLine()) & 0xff);
  };
  i2c.onStop = () => {
    flush();
    address = null;
    i2c.completeStop();
  };
});

let resetHeld = false;
const watchdog = mcu.peripherals[0x40058]; // rp2040js keeps it in its peripheral table only
// The emulated test stand's mark (sbmb.pico.runtime.EMULATED_MARK): WATCHDOG SCRATCH0/1 hold it from
// power-on.
// A real Pico powers up with them zero and only a program writing them could fake it.
watchdog.scratchData[0] = 0x53424d42; // "SBMB"
watchdog.scratchData[1] = 0x53494d21; // "SIM!"
watchdog.onWatchdogTrigger = () => {
  // rp2040js's periodic alarm fires again at once from a counter at 0, inside the same clock tick: the
  // reset stops the watchdog as the chip's does (its CTRL ENABLE clears)
  watchdog.enable = false;
  watchdog.timer.enable = false;
  watchdog.alarm.enable = false;
  if (!resetHeld) {
    resetHeld = true;
    out('wdt ' + nowUs().toFixed(3));
  }
};

let watched = [];

function pinState(n) {
  if (resetHeld) return n + ':z';
  const pin = mcu.gpio[n];
  const fn = pin.functionSelect;
  if (fn === FUNCTION_PWM) {
    const ch = mcu.pwm.channels[(n >> 1) & 7];
    const enabled = ch.csr & 1;
    const top = ch.top + 1;
    const level = n & 1 ? ch.cc >>> 16 : ch.cc & 0xffff;
    const duty = enabled ? Math.min(level, top) / top : 0;
    const div = (ch.div >> 4) + (ch.div & 0xf) / 16;
    const periodUs = (top * (div || 256) / CLOCK_HZ) * 1e6; // DIV_INT 0 means 256
    return n + ':p:' + duty.toFixed(6) + ':' + periodUs.toFixed(3);
  }
  if (fn === FUNCTION_SIO && pin.outputEnable) return n + (pin.outputValue ? ':h' : ':l');
  return n + ':z';
}

function run(us) {
  const target = mcu.clock.nanos + us * 1000;
  const { core, clock } = mcu;
  while (clock.nanos < target) {
    if (resetHeld) {
      clock.tick(target - clock.nanos);
    } else if (core.waiting) {
      const toAlarm = clock.nanosToNextAlarm;
      clock.tick(Math.max(NANOS_PER_CYCLE, Math.min(toAlarm, target - clock.nanos)));
    } else {
      clock.tick(core.executeInstruction() * NANOS_PER_CYCLE);
    }
  }
}

mcu.core.PC = 0x10000000;
for (;;) {
  const words = readLine().trim().split(/\s+/);
  const cmd = words[0];
  if (cmd === 'step') {
    run(Number(words[1]));
    out('at ' + nowUs().toFixed(3) + ' ' + mcu.core.cycles + ' ' + watched.map(pinState).join(' '));
  } else if (cmd === 'watch') {
    watched = words.slice(1).map(Number);
    out('ok');
  } else if (cmd === 'uart') {
    const uart = mcu.uart[Number(words[1])];
    for (const b of Buffer.from(words[2], 'hex')) uart.feedByte(b);
    out('ok');
  } else if (cmd === 'scratch') {
    watchdog.scratchData[Number(words[1])] = Number(words[2]) >>> 0;
    out('ok');
  } else if (cmd === 'quit') {
    process.exit(0);
  } else if (cmd !== '') {
    out('error unknown command ' + cmd);
  }
}
