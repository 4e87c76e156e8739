// sbmb bridge: the Nano between the Pi (UART0, 115200 baud, docs/protocol.md) and the bike's
// MPU-9250, L293D motors, steering servo and HC-05. Streams raw IMU samples at 100 Hz (the full-scale
// registers re-checked with every sample, the rest of the table one register per sample), applies
// actuator commands while armed, stops the motors and disarms 200 ms after the Pi's last valid
// message (Timer2's overflow interrupt checks the deadline every 128 us, whatever the main loop does),
// and rations the HC-05's bytes so that a continuous stream cannot starve the rest.
#include <Arduino.h>
#include <Wire.h>
#include <SoftwareSerial.h>
#include <avr/sleep.h>
#include <avr/wdt.h>
#include "frame.h"
#include "mpu9250.h"
#include "outputs.h"

#define FW_MAJOR 2
#define FW_MINOR 0
#define PI_BAUD 115200
#define HC05_RX_PIN 10 /* PB2: pin-change interrupt group 0 */
#define HC05_TX_PIN 11
#define HC05_BAUD 9600
#define LED_PIN 13
#define IMU_PERIOD_US 10000UL
#define LINK_TIMEOUT_US 200000UL
#define IMU_RETRY_MS 1000
#define IMU_FAULT_LIMIT 10 // consecutive failed reads before the IMU counts as lost
#define RC_MAX 16
#define PWM_MAX 255
#define SERVO_CDEG_MAX 18000
// HC-05 budget: SoftwareSerial holds interrupts off for a whole byte (1.04 ms at 9600 baud), so a
// continuous stream would take ~95 % of the CPU and corrupt the Pi's UART bytes. The Nano accepts at
// most RC_BURST bytes at once and one more per RC_REFILL_US (50 bytes/s; the RC app sends <= 20/s);
// beyond that it stops listening (pin-change interrupt off) and listens again only once the line has
// been idle for RC_IDLE_US (longer than any run of high bits inside a byte), so the next falling edge
// is a start bit and no byte is misframed. SBMB_RC_UNLIMITED builds the old behaviour (benchmarks).
#define RC_BURST 3
#define RC_REFILL_US 20000UL
#define RC_IDLE_US 1100UL
#define RC_LISTEN_TRY_US 50000UL // a flood keeps the line busy: look for the idle line this often

// MCUSR at reset (brown-out, watchdog, ...), saved before anything clears it.
uint8_t reset_cause __attribute__((section(".noinit")));
void save_reset_cause(void) __attribute__((naked, used, section(".init3")));
void save_reset_cause(void)
{
    reset_cause = MCUSR;
    MCUSR = 0;
    wdt_disable();
}

static SoftwareSerial hc05(HC05_RX_PIN, HC05_TX_PIN);
static frame_parser_t parser;
static mpu_state_t mpu;
static mpu_sample_t sample;
static volatile uint8_t armed, link_expired;
static volatile uint32_t link_deadline_us;
static uint8_t tx_seq, rx_seq_last, rx_seq_seen, imu_failures, imu_suspect, rc_tokens = RC_BURST, rc_muted;
static uint16_t rx_ok, rx_bad_length, rx_unknown, rx_seq_gaps, link_timeouts, i2c_errors, imu_missed,
    rc_dropped;
static uint32_t next_imu_us, last_imu_init_ms, rc_refill_us, rc_listen_try_us;

// The link watchdog: every 128 us (Timer2 overflows at 7.8 kHz, the wheel's PWM), independent of the
// main loop. A deadline passed while armed stops both motors at once; the loop reports it.
ISR(TIMER2_OVF_vect)
{
    if (armed && (int32_t)(micros() - link_deadline_us) >= 0) {
        motors_off();
        armed = 0;
        link_expired = 1;
    }
}

static void restart_link_watchdog(void)
{
    uint32_t deadline = micros() + LINK_TIMEOUT_US;
    cli();
    link_deadline_us = deadline;
    sei();
}

static uint8_t *put16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    return p + 2;
}

static int16_t get16(const uint8_t *p) { return (int16_t)(p[0] | ((uint16_t)p[1] << 8)); }

static void send(uint8_t type, const uint8_t *payload, uint8_t len)
{
    uint8_t buf[FRAME_MAX];
    uint8_t n = frame_encode(buf, type, tx_seq++, payload, len);
    Serial.write(buf, n);
}

static void send_error(uint8_t code, uint8_t detail)
{
    uint8_t payload[2] = {code, detail};
    send(MSG_ERROR, payload, 2);
}

static void send_status(void)
{
    uint8_t payload[31], *p = payload + 8;
    payload[0] = FW_MAJOR;
    payload[1] = FW_MINOR;
    payload[2] = (armed ? 1 : 0) | (mpu.imu_ok ? 2 : 0) | (mpu.mag_ok ? 4 : 0);
    payload[3] = reset_cause;
    payload[4] = mpu.who_am_i;
    payload[5] = mpu.asa[0];
    payload[6] = mpu.asa[1];
    payload[7] = mpu.asa[2];
    p = put16(p, rx_ok);
    p = put16(p, parser.bad_crc);
    p = put16(p, parser.bad_length + rx_bad_length);
    p = put16(p, rx_unknown);
    p = put16(p, rx_seq_gaps);
    p = put16(p, link_timeouts);
    p = put16(p, i2c_errors);
    p = put16(p, imu_missed);
    *p++ = mpu.accel_range_g;
    p = put16(p, mpu.gyro_range_dps);
    p = put16(p, rc_dropped);
    put16(p, mpu.repairs);
    send(MSG_STATUS, payload, sizeof(payload));
}

static void send_imu(uint32_t t_us)
{
    uint8_t payload[25], *p = payload, i;
    for (i = 0; i < 4; i++)
        *p++ = (uint8_t)(t_us >> (8 * i));
    for (i = 0; i < 3; i++)
        p = put16(p, sample.acc[i]);
    p = put16(p, sample.temp);
    for (i = 0; i < 3; i++)
        p = put16(p, sample.gyr[i]);
    for (i = 0; i < 3; i++)
        p = put16(p, sample.mag[i]);
    *p = sample.flags;
    send(MSG_IMU, payload, sizeof(payload));
}

static void disarm(void)
{
    armed = 0;
    motors_off();
    digitalWrite(LED_PIN, LOW);
}

static uint8_t expected_length(uint8_t type)
{
    switch (type) {
    case MSG_SET_OUTPUTS: return 6;
    case MSG_ARM: return 1;
    case MSG_HEARTBEAT: return 0;
    case MSG_GET_STATUS: return 0;
    default: return 0xFF;
    }
}

static void set_outputs(const uint8_t *payload)
{
    int16_t wheel = get16(payload), drive = get16(payload + 2);
    uint16_t servo = (uint16_t)get16(payload + 4);
    if (wheel < -PWM_MAX || wheel > PWM_MAX)
        return send_error(ERR_BAD_VALUE, 0);
    if (drive < -PWM_MAX || drive > PWM_MAX)
        return send_error(ERR_BAD_VALUE, 1);
    if (servo > SERVO_CDEG_MAX)
        return send_error(ERR_BAD_VALUE, 2);
    if (!armed)
        return send_error(ERR_NOT_ARMED, MSG_SET_OUTPUTS);
    wheel_set(wheel);
    drive_set(drive);
    servo_set_cdeg(servo);
}

static void handle(const frame_t *f)
{
    uint8_t want = expected_length(f->type);
    if (want == 0xFF) {
        rx_unknown++;
        return send_error(ERR_UNKNOWN_TYPE, f->type);
    }
    if (f->len != want) {
        rx_bad_length++;
        return send_error(ERR_BAD_LENGTH, f->type);
    }
    rx_ok++;
    if (rx_seq_seen)
        rx_seq_gaps += (uint8_t)(f->seq - rx_seq_last - 1);
    rx_seq_last = f->seq;
    rx_seq_seen = 1;
    restart_link_watchdog();
    switch (f->type) {
    case MSG_SET_OUTPUTS:
        set_outputs(f->payload);
        break;
    case MSG_ARM:
        if (f->payload[0] > 1)
            return send_error(ERR_BAD_VALUE, 0);
        disarm();
        link_expired = 0;
        armed = f->payload[0];
        digitalWrite(LED_PIN, armed ? HIGH : LOW);
        send_status();
        break;
    case MSG_GET_STATUS:
        send_status();
        break;
    default: // MSG_HEARTBEAT: only keeps the link alive
        break;
    }
}

static void poll_pi(void)
{
    frame_t f;
    while (Serial.available()) {
        frame_push(&parser, (uint8_t)Serial.read());
        while (frame_next(&parser, &f))
            handle(&f);
    }
}

static void poll_link_watchdog(void)
{
    if (link_expired) { // the timer interrupt already stopped the motors
        link_expired = 0;
        disarm();
        link_timeouts++;
        send_error(ERR_LINK_TIMEOUT, 0);
    }
}

static uint8_t check_registers(void);
static void rc_try_listen(void);

static void imu_lost(void)
{
    mpu.imu_ok = 0;
    disarm();
    send_error(ERR_IMU_FAULT, mpu.last_error);
}

static void poll_imu(void)
{
    uint32_t now = micros();
    uint8_t ok;
    if (!mpu.imu_ok) {
        if (millis() - last_imu_init_ms >= IMU_RETRY_MS) {
            last_imu_init_ms = millis();
            if (!mpu_init(&mpu))
                send_error(ERR_IMU_FAULT, mpu.last_error);
            next_imu_us = micros();
        }
        return;
    }
    if ((int32_t)(now - next_imu_us) < 0)
        return;
    next_imu_us += IMU_PERIOD_US;
    if ((int32_t)(now - next_imu_us) >= 0) { // fell behind: skip, never burst
        uint16_t behind = (uint16_t)((now - next_imu_us) / IMU_PERIOD_US) + 1;
        imu_missed += behind;
        next_imu_us += (uint32_t)behind * IMU_PERIOD_US;
    }
    ok = mpu_read_motion(&mpu, &sample);
    poll_pi(); // a command that arrived during the transfer is applied now, not after the next one
    if (ok && !check_registers())
        return; // the sample may be at a wrong scale: dropped, the table restored
    if (ok)
        ok = mpu_read_mag(&mpu, &sample);
    poll_pi();
    if (ok) {
        imu_failures = 0;
        send_imu(now);
        rc_try_listen();
    } else {
        i2c_errors++;
        imu_suspect = 1; // a chip that stops answering may have restarted: check it all when it is back
        if (++imu_failures >= IMU_FAULT_LIMIT)
            imu_lost();
    }
}

// The scale pair after every sample read (a changed scale drops that sample), one more table register
// in turn, the whole table after failed transfers. A changed register is repaired at once.
static uint8_t check_registers(void)
{
    uint8_t scales = mpu_check_scales(&mpu), rest = 1;
    if (scales == 1)
        rest = imu_suspect ? mpu_check_all(&mpu) : mpu_check_next(&mpu);
    if (scales == 2 || rest == 2)
        return 1; // the transfer failed: the next cycle tries again
    imu_suspect = 0;
    if (scales == 1 && rest == 1)
        return 1;
    if (!mpu_repair(&mpu)) {
        imu_lost();
        return 0;
    }
    send_error(ERR_IMU_REPAIRED, mpu.bad_reg);
    return rest == 0 && scales == 1; // a scale change drops the sample; another register does not
}

static void rc_refill(void)
{
    uint32_t now = micros();
    while ((uint32_t)(now - rc_refill_us) >= RC_REFILL_US) {
        rc_refill_us += RC_REFILL_US;
        if (rc_tokens < RC_BURST)
            rc_tokens++;
    }
}

// Listening again: only when a byte of budget is back and the line has been idle (high) longer than
// any run of high bits inside a byte, so the next falling edge is a start bit.
static void rc_try_listen(void)
{
    uint32_t t0;
#ifndef SBMB_RC_UNLIMITED
    rc_refill();
    t0 = micros();
    if (!rc_muted || !rc_tokens || (uint32_t)(t0 - rc_listen_try_us) < RC_LISTEN_TRY_US)
        return;
    rc_listen_try_us = t0;
    while ((uint32_t)(micros() - t0) < RC_IDLE_US)
        if (!(PINB & _BV(PINB2)))
            return; // still streaming
    PCIFR = _BV(PCIF0);
    PCICR |= _BV(PCIE0);
    rc_muted = 0;
#endif
}

static void poll_hc05(void)
{
    uint8_t bytes[RC_MAX], n = 0;
#ifndef SBMB_RC_UNLIMITED
    rc_refill();
#endif
    while (n < RC_MAX && hc05.available()) {
        uint8_t b = (uint8_t)hc05.read();
#ifndef SBMB_RC_UNLIMITED
        if (!rc_tokens) {
            rc_dropped++;
            continue;
        }
        rc_tokens--;
#endif
        bytes[n++] = b;
    }
#ifndef SBMB_RC_UNLIMITED
    if (!rc_tokens && !rc_muted) { // over budget: stop receiving (the interrupt costs a byte's time)
        PCICR &= ~_BV(PCIE0);
        rc_muted = 1;
    }
#endif
    if (n)
        send(MSG_RC_BYTES, bytes, n);
}

static void sleep_until_interrupt(void)
{
    cli();
    if (!Serial.available() && !hc05.available()) {
        sleep_enable();
        sei();
        sleep_cpu();
        sleep_disable();
    }
    sei();
}

void setup()
{
    outputs_init();
    pinMode(LED_PIN, OUTPUT);
    frame_parser_init(&parser);
    Serial.begin(PI_BAUD);
    hc05.begin(HC05_BAUD);
    Wire.begin();
    Wire.setClock(400000);
    Wire.setWireTimeout(5000, true);
    wdt_enable(WDTO_250MS);
    TIMSK2 |= _BV(TOIE2); // the link watchdog's tick
    rc_refill_us = micros();
    last_imu_init_ms = millis();
    if (!mpu_init(&mpu))
        send_error(ERR_IMU_FAULT, mpu.last_error);
    next_imu_us = micros();
    set_sleep_mode(SLEEP_MODE_IDLE);
    send_status();
}

void loop()
{
    wdt_reset();
    poll_hc05(); // first: under a byte stream the loop runs only between two bytes
    poll_pi();
    poll_link_watchdog();
    poll_imu();
    sleep_until_interrupt();
}
