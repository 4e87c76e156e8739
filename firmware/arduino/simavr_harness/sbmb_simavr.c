/* sbmb_simavr: runs the bridge firmware ELF in simavr (ATmega328P, 16 MHz) for tests and HIL.
 *
 *   sbmb_simavr FIRMWARE.elf [--link PATH]
 *
 * UART0 is bridged to a pty (its slave path is the first output line, "pty PATH"; --link also makes
 * a symlink). An emulated MPU-9250 + AK8963 answers on I2C with samples set by commands. Simulated
 * time only moves on "step" or "run", so a test can open the port before anything is sent.
 *
 * Commands (stdin, one per line) and replies (stdout, one line each):
 *   step US            run US microseconds of simulated time -> "at T OUT" (OUT: bytes written to the
 *                      pty so far)
 *   sync N             wait until N bytes in all came from the pty (the kernel may hold some) -> "at T OUT"
 *   run / pause        free-run (polling stdin) / stop -> "at T"
 *   imu AX AY AZ TEMP GX GY GZ     set accel/temperature/gyro registers (chip counts) -> "ok"
 *   mag MX MY MZ [ST2]             set magnetometer counts and ST2 -> "ok"
 *   chip on|off        MPU-9250 present or silent (NACK) on the bus -> "ok"
 *   chip flaky P [SEED]  present, but each transfer is NACKed with probability P (an intermittent
 *                      contact; a fixed pseudo-random sequence from SEED, default 1) -> "ok"
 *   brownout           the MPU-9250 and AK8963 restart at their power-on register values (+-2 g, bypass
 *                      off) and NACK for 10 ms, as after a supply dip -> "ok"
 *   reg R V            set MPU-9250 register R to V behind the firmware's back -> "ok"
 *   rc HEX             send bytes to the HC-05 pin D10 at 9600 baud -> "ok"
 *   rcloop HEX|off     send HEX over and over, back to back (a continuous stream), until "rcloop off" -> "ok"
 *   state              -> "state T wheel=D in1=L in2=L drive=D in3=L in4=L servo=US period=US led=L
 *                      resets=N wdtcsr=R rc_sent=N accel_config=V" (R: the watchdog control register;
 *                      rc_sent: HC-05 bytes sent in all; V: the emulated ACCEL_CONFIG)
 *   unplug / plug      close the pty (the port disappears) / make a new one -> "ok" / "pty PATH"
 *   quit
 * Events, as they happen (T = simulated time in us):
 *   pwm wheel|drive DUTY T; pin NAME LEVEL T; servo WIDTH_US PERIOD_US T; rx N T (N bytes from the
 *   pty entered the UART); reset T (the AVR was reset, e.g. by its watchdog).
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_irq.h>
#include <sim_io.h>
#include <sim_cycle_timers.h>
#include <avr_extint.h>
#include <avr_ioport.h>
#include <avr_timer.h>
#include <avr_twi.h>
#include <avr_uart.h>

#define F_CPU 16000000ULL
#define CYCLES_PER_US 16ULL
#define SERVICE_CYCLES 800 /* pty polling interval: 50 us, below one byte time at 115200 baud */
#define OUTBUF_MAX (1 << 20)
#define MPU_ADDR 0x68
#define AK_ADDR 0x0C
#define MAG_PERIOD_CYCLES (F_CPU / 100)
#define RC_BIT_CYCLES (F_CPU / 9600.0)
#define RC_QUEUE 256

static avr_t *avr;
static FILE *ctl; /* replies and events; simavr's own prints go to stderr */
static const char *link_path;

/* ---------- time ---------- */
static double now_us(void) { return (double)avr->cycle / CYCLES_PER_US; }

/* simavr sleeps in wall time while the AVR sleeps; we run as fast as we can ("step") or pace
 * ourselves ("run"). */
static void no_wall_sleep(avr_t *a, avr_cycle_count_t how_long) {}

static double wall_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e6 + ts.tv_nsec / 1e3;
}

/* ---------- pty <-> UART0 ---------- */
static int pty_master = -1, pty_slave = -1;
static char pty_name[256];
static uint8_t inbuf[65536];
static uint64_t in_total, out_total; /* bytes read from / written to the pty */
static size_t in_head, in_len;
static uint8_t *outbuf;
static size_t out_len;
static int uart_xon = 1;
static avr_irq_t *uart_input;

static void pty_open(void)
{
    struct termios t;
    if (openpty(&pty_master, &pty_slave, pty_name, NULL, NULL) < 0) {
        perror("openpty");
        exit(1);
    }
    tcgetattr(pty_slave, &t);
    cfmakeraw(&t);
    tcsetattr(pty_slave, TCSANOW, &t);
    fcntl(pty_master, F_SETFL, fcntl(pty_master, F_GETFL) | O_NONBLOCK);
    if (link_path) {
        unlink(link_path);
        if (symlink(pty_name, link_path) < 0) {
            perror("symlink");
            exit(1);
        }
    }
    in_head = in_len = out_len = 0;
    in_total = out_total = 0;
    fprintf(ctl, "pty %s\n", link_path ? link_path : pty_name);
    fflush(ctl);
}

static void pty_close(void)
{
    if (pty_master >= 0) {
        close(pty_master);
        close(pty_slave);
    }
    pty_master = pty_slave = -1;
    if (link_path)
        unlink(link_path);
    in_head = in_len = out_len = 0;
}

static void uart_feed(void)
{
    while (uart_xon && in_len) {
        uint8_t b = inbuf[in_head++];
        in_len--;
        avr_raise_irq(uart_input, b);
    }
    if (!in_len)
        in_head = 0;
}

static void on_uart_out(avr_irq_t *irq, uint32_t value, void *param)
{
    if (pty_master < 0)
        return;
    if (out_len < OUTBUF_MAX)
        outbuf[out_len++] = (uint8_t)value;
}

static void on_xon(avr_irq_t *irq, uint32_t value, void *param)
{
    uart_xon = 1;
    uart_feed();
}

static void on_xoff(avr_irq_t *irq, uint32_t value, void *param) { uart_xon = 0; }

static void pty_read(void)
{
    ssize_t n;
    size_t end = in_head + in_len;
    if (end == sizeof(inbuf))
        return;
    n = read(pty_master, inbuf + end, sizeof(inbuf) - end);
    if (n > 0) {
        in_len += n;
        in_total += n;
        fprintf(ctl, "rx %zd %.4f\n", n, now_us());
        uart_feed();
    }
}

static void pty_service(void)
{
    if (pty_master < 0)
        return;
    if (out_len) {
        ssize_t n = write(pty_master, outbuf, out_len);
        if (n > 0) {
            memmove(outbuf, outbuf + n, out_len - n);
            out_len -= n;
            out_total += n;
        }
    }
    pty_read();
}

/* Waits (wall time, at most 5 s) until `total` bytes have come from the pty: the kernel may still hold
 * bytes the other side wrote before it asked us to step. */
static void pty_sync(uint64_t total)
{
    int waited_ms = 0;
    while (pty_master >= 0 && in_total < total && waited_ms < 5000) {
        struct pollfd p = {pty_master, POLLIN, 0};
        if (poll(&p, 1, 10) <= 0)
            waited_ms += 10;
        pty_read();
    }
}

/* ---------- emulated MPU-9250 + AK8963 ---------- */
static uint8_t mpu_reg[128], ak_reg[32];
static const uint8_t ak_asa[3] = {176, 177, 165};
static int chip_present = 1;
static double chip_flaky_p; /* probability that a transfer (its START) is NACKed */
static uint32_t chip_flaky_state = 1;

static int chip_flaky_nack(void)
{
    if (chip_flaky_p <= 0)
        return 0;
    chip_flaky_state = chip_flaky_state * 1664525u + 1013904223u; /* Numerical Recipes' LCG */
    return (chip_flaky_state >> 8) * (1.0 / 16777216.0) < chip_flaky_p;
}
static int i2c_target; /* 0 none, MPU_ADDR, AK_ADDR */
static int i2c_first_byte;
static uint8_t i2c_reg;
static uint64_t mag_last_read_period = ~0ULL;
static avr_irq_t *twi_irq; /* our two IRQs: [0] from the AVR, [1] to the AVR */

static avr_cycle_count_t mpu_busy_until; /* a reset chip NACKs until then */
#define MPU_RESET_CYCLES (F_CPU / 100) /* 10 ms */

/* Power-on values (register map: 0 but PWR_MGMT_1 = 0x01 and WHO_AM_I); the data registers keep the
 * last values set by "imu". */
static void mpu_reset_registers(void)
{
    uint8_t data[14];
    memcpy(data, mpu_reg + 0x3B, sizeof(data));
    memset(mpu_reg, 0, sizeof(mpu_reg));
    memcpy(mpu_reg + 0x3B, data, sizeof(data));
    mpu_reg[0x6B] = 0x01;
    mpu_reg[0x75] = 0x71; /* WHO_AM_I: MPU-9250 */
    mpu_busy_until = avr ? avr->cycle + MPU_RESET_CYCLES : 0;
}

static void ak_reset_registers(void)
{
    uint8_t data[7];
    memcpy(data, ak_reg + 0x03, sizeof(data));
    memset(ak_reg, 0, sizeof(ak_reg));
    memcpy(ak_reg + 0x03, data, sizeof(data));
    ak_reg[0x00] = 0x48;
}

static void put_be16(uint8_t *p, int v) { p[0] = (uint8_t)(v >> 8); p[1] = (uint8_t)v; }

static int ak_continuous(void) { return (ak_reg[0x0A] & 0x0F) == 0x06 || (ak_reg[0x0A] & 0x0F) == 0x02; }

static uint8_t ak_read(uint8_t reg)
{
    uint64_t period = avr->cycle / MAG_PERIOD_CYCLES;
    if (reg >= 0x10 && reg <= 0x12)
        return (ak_reg[0x0A] & 0x0F) == 0x0F ? ak_asa[reg - 0x10] : 0;
    if (reg == 0x02)
        return ak_continuous() && period != mag_last_read_period ? 0x01 : 0x00;
    if (reg == 0x09) /* reading ST2 ends the data read: DRDY clears until the next sample */
        mag_last_read_period = period;
    return reg < sizeof(ak_reg) ? ak_reg[reg] : 0;
}

static void chip_write(uint8_t reg, uint8_t value)
{
    if (i2c_target == MPU_ADDR) {
        if (reg == 0x6B && (value & 0x80)) { /* H_RESET */
            mpu_reset_registers();
            return;
        }
        if (reg == 0x75 || (reg >= 0x3A && reg <= 0x48))
            return; /* read-only */
        mpu_reg[reg & 0x7F] = value;
    } else if (reg == 0x0A) {
        ak_reg[reg] = value;
    } else if (reg == 0x0B && (value & 0x01)) { /* AK8963 soft reset */
        ak_reset_registers();
    }
}

static void twi_reply(uint8_t msg, uint8_t addr, uint8_t data)
{
    avr_raise_irq(twi_irq + 1, avr_twi_irq_msg(msg, addr, data));
}

static void on_twi(avr_irq_t *irq, uint32_t value, void *param)
{
    avr_twi_msg_irq_t v;
    v.u.v = value;
    if (v.u.twi.msg & TWI_COND_STOP)
        i2c_target = 0;
    if (v.u.twi.msg & TWI_COND_START) {
        uint8_t addr7 = v.u.twi.addr >> 1;
        int bypass = mpu_reg[0x37] & 0x02;
        i2c_target = 0;
        if (chip_present && avr->cycle >= mpu_busy_until
            && (addr7 == MPU_ADDR || (addr7 == AK_ADDR && bypass)) && !chip_flaky_nack()) {
            i2c_target = addr7;
            i2c_first_byte = !(v.u.twi.addr & 1);
            twi_reply(TWI_COND_ACK, v.u.twi.addr, 1);
        }
        return;
    }
    if (!i2c_target)
        return;
    if (v.u.twi.msg & TWI_COND_WRITE) {
        twi_reply(TWI_COND_ACK, v.u.twi.addr, 1);
        if (i2c_first_byte) {
            i2c_reg = v.u.twi.data;
            i2c_first_byte = 0;
        } else {
            chip_write(i2c_reg++, v.u.twi.data);
        }
    }
    if (v.u.twi.msg & TWI_COND_READ) {
        uint8_t data = i2c_target == MPU_ADDR ? mpu_reg[i2c_reg & 0x7F] : ak_read(i2c_reg);
        i2c_reg++;
        twi_reply(TWI_COND_READ, v.u.twi.addr, data);
    }
}

/* ---------- HC-05: 9600 baud 8N1 bit-banged into D10 (PB2) ---------- */
static uint8_t rc_queue[RC_QUEUE];
static int rc_head, rc_len, rc_bit = -1;
static uint8_t rc_loop[RC_QUEUE];
static int rc_loop_len, rc_loop_next;
static uint64_t rc_sent;
static avr_cycle_count_t rc_start;
static avr_irq_t *rc_pin;

static avr_cycle_count_t rc_tick(avr_t *a, avr_cycle_count_t when, void *param)
{
    int level;
    if (rc_bit < 0) { /* start a byte */
        if (!rc_len && rc_loop_len) { /* a continuous stream: the pattern again, back to back */
            rc_queue[rc_head] = rc_loop[rc_loop_next];
            rc_loop_next = (rc_loop_next + 1) % rc_loop_len;
            rc_len = 1;
        }
        if (!rc_len)
            return 0;
        rc_bit = 0;
        rc_start = when;
    }
    if (rc_bit == 0)
        level = 0;
    else if (rc_bit <= 8)
        level = (rc_queue[rc_head] >> (rc_bit - 1)) & 1;
    else
        level = 1;
    avr_raise_irq(rc_pin, level);
    if (++rc_bit > 9) { /* stop bit sent: next byte after it */
        rc_head = (rc_head + 1) % RC_QUEUE;
        rc_len--;
        rc_bit = -1;
        rc_sent++;
    }
    return rc_start + (avr_cycle_count_t)((rc_bit < 0 ? 10 : rc_bit) * RC_BIT_CYCLES + 0.5);
}

static void rc_kick(int was_idle)
{
    if (was_idle && (rc_len || rc_loop_len))
        avr_cycle_timer_register(avr, 1, rc_tick, NULL);
}

static void rc_loop_set(const char *hex)
{
    unsigned int b;
    int idle = (rc_len == 0 && rc_bit < 0 && !rc_loop_len);
    rc_loop_len = rc_loop_next = 0;
    if (!strcmp(hex, "off"))
        return;
    while (sscanf(hex, "%2x", &b) == 1 && rc_loop_len < RC_QUEUE) {
        rc_loop[rc_loop_len++] = (uint8_t)b;
        hex += 2;
    }
    rc_kick(idle);
}

static void rc_send(const char *hex)
{
    unsigned int b;
    int idle = (rc_len == 0 && rc_bit < 0 && !rc_loop_len);
    while (sscanf(hex, "%2x", &b) == 1 && rc_len < RC_QUEUE) {
        rc_queue[(rc_head + rc_len++) % RC_QUEUE] = (uint8_t)b;
        hex += 2;
    }
    rc_kick(idle);
}

/* ---------- outputs ---------- */
enum { P_IN1, P_IN2, P_IN3, P_IN4, P_LED, P_COUNT };
static const char *pin_names[P_COUNT] = {"in1", "in2", "in3", "in4", "led"};
static int pin_level[P_COUNT];
static int wheel_duty, drive_duty, resets;
static avr_cycle_count_t servo_rise, servo_period;
static double servo_width_us;

static void on_pin(avr_irq_t *irq, uint32_t value, void *param)
{
    int i = (int)(intptr_t)param;
    if (pin_level[i] == (int)value)
        return;
    pin_level[i] = value;
    fprintf(ctl, "pin %s %u %.4f\n", pin_names[i], value, now_us());
}

static void on_pwm(avr_irq_t *irq, uint32_t value, void *param)
{
    int *duty = param == (void *)0 ? &wheel_duty : &drive_duty;
    *duty = value;
    fprintf(ctl, "pwm %s %u %.4f\n", param == (void *)0 ? "wheel" : "drive", value, now_us());
}

/* Servo: the width is OCR1A in 0.5 us ticks (simavr 1.6 keeps the old compare time on the pin after
 * an OCR1A write in fast PWM mode, so the pin edges give only the period). */
static void on_servo_ocr(avr_irq_t *irq, uint32_t value, void *param)
{
    double w = value / 2.0;
    if (w == servo_width_us)
        return;
    servo_width_us = w;
    fprintf(ctl, "servo %.4f %.4f %.4f\n", w, (double)servo_period / CYCLES_PER_US, now_us());
}

static void on_servo_pin(avr_irq_t *irq, uint32_t value, void *param)
{
    static int level;
    if ((int)value == level)
        return;
    level = value;
    if (value) {
        if (servo_rise)
            servo_period = avr->cycle - servo_rise;
        servo_rise = avr->cycle;
    }
}

/* OCR1A [0.5 us ticks] while OC1A drives D9 (COM1A1 in TCCR1A), else no pulses. */
static double servo_register_us(void)
{
    const int tccr1a = 0x80, ocr1al = 0x88, ocr1ah = 0x89;
    if (!(avr->data[tccr1a] & 0x80))
        return 0;
    return (avr->data[ocr1al] | (avr->data[ocr1ah] << 8)) / 2.0;
}

static void report_state(void)
{
    fprintf(ctl, "state %.4f wheel=%d in1=%d in2=%d drive=%d in3=%d in4=%d servo=%.4f period=%.4f"
                 " led=%d resets=%d wdtcsr=%d rc_sent=%llu accel_config=%d\n",
            now_us(), wheel_duty, pin_level[P_IN1], pin_level[P_IN2], drive_duty, pin_level[P_IN3],
            pin_level[P_IN4], servo_register_us(), (double)servo_period / CYCLES_PER_US,
            pin_level[P_LED], resets, avr->data[0x60], (unsigned long long)rc_sent, mpu_reg[0x1C]);
}

/* ---------- wiring ---------- */
static void watch_pin(char port, int bit, int index)
{
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(port), bit), on_pin,
                            (void *)(intptr_t)index);
}

static void connect_all(void)
{
    static const char *twi_names[2] = {"32<mpu.in", "8>mpu.out"};
    uint32_t flags = 0;
    avr_irq_t *irq;

    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POOL_SLEEP);
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    uart_input = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                            on_uart_out, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), on_xon, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), on_xoff, NULL);

    twi_irq = avr_alloc_irq(&avr->irq_pool, 0, 2, twi_names);
    avr_irq_register_notify(twi_irq + 0, on_twi, NULL);
    avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT), twi_irq + 0);
    avr_connect_irq(twi_irq + 1, avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT));

    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_TIMER_GETIRQ('2'), TIMER_IRQ_OUT_PWM1),
                            on_pwm, (void *)0);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_TIMER_GETIRQ('0'), TIMER_IRQ_OUT_PWM0),
                            on_pwm, (void *)1);
    irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 1); /* D9 = PB1 = OC1A */
    avr_irq_register_notify(irq, on_servo_pin, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_TIMER_GETIRQ('1'), TIMER_IRQ_OUT_PWM0),
                            on_servo_ocr, NULL);
    watch_pin('D', 4, P_IN1);
    watch_pin('D', 2, P_IN2);
    watch_pin('D', 7, P_IN3);
    watch_pin('B', 0, P_IN4);
    watch_pin('B', 5, P_LED);

    rc_pin = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 2); /* D10 = PB2: HC-05 TX -> Nano RX */
    avr_raise_irq(rc_pin, 1);
}

/* ---------- run loop ---------- */
static int handle(char *line, int *running);

static int poll_stdin(void)
{
    struct pollfd p = {0, POLLIN, 0};
    return poll(&p, 1, 0) > 0;
}

/* A sleeping AVR jumps to its next timer event; this one makes "step" end on time. */
static avr_cycle_count_t step_end(avr_t *a, avr_cycle_count_t when, void *param) { return 0; }

/* Runs until `until` cycles (or forever when running freely); returns 0 on quit. */
static int run_until(avr_cycle_count_t until, int free_running)
{
    avr_cycle_count_t next_service = avr->cycle;
    uint64_t services = 0;
    int running = free_running;
    double wall0 = wall_us(), sim0 = now_us();
    if (!free_running && until > avr->cycle)
        avr_cycle_timer_register(avr, until - avr->cycle, step_end, NULL);
    while (free_running ? running : avr->cycle < until) {
        int state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed) {
            fprintf(ctl, "crash %d %.4f\n", state, now_us());
            fflush(ctl);
            return 0;
        }
        if (avr->cycle >= next_service) {
            next_service = avr->cycle + SERVICE_CYCLES;
            pty_service();
            if (free_running && (++services % 64) == 0) {
                double ahead = (now_us() - sim0) - (wall_us() - wall0);
                if (ahead > 1000)
                    usleep((useconds_t)ahead);
                fflush(ctl);
                if (poll_stdin()) {
                    char line[4096];
                    if (!fgets(line, sizeof(line), stdin) || !handle(line, &running))
                        return 0;
                }
            }
        }
    }
    pty_service();
    return 1;
}

static void (*mcu_reset)(avr_t *a);


static int handle(char *line, int *running)
{
    int v[8];
    char word[16], arg[4096];
    if (sscanf(line, "%15s", word) != 1)
        return 1;
    if (!strcmp(word, "step")) {
        double us = 0;
        sscanf(line, "%*s %lf", &us);
        if (!run_until(avr->cycle + (avr_cycle_count_t)(us * CYCLES_PER_US + 0.5), 0))
            return 0;
        fprintf(ctl, "at %.4f %llu\n", now_us(), (unsigned long long)out_total);
    } else if (!strcmp(word, "sync")) {
        unsigned long long total = 0;
        sscanf(line, "%*s %llu", &total);
        pty_sync(total);
        fprintf(ctl, "at %.4f %llu\n", now_us(), (unsigned long long)out_total);
    } else if (!strcmp(word, "run")) {
        fprintf(ctl, "ok\n");
        fflush(ctl);
        if (!run_until(0, 1))
            return 0;
    } else if (!strcmp(word, "pause")) {
        *running = 0;
        fprintf(ctl, "at %.4f\n", now_us());
    } else if (!strcmp(word, "imu") && sscanf(line, "%*s %d %d %d %d %d %d %d",
                                              v, v + 1, v + 2, v + 3, v + 4, v + 5, v + 6) == 7) {
        int i;
        for (i = 0; i < 3; i++) {
            put_be16(mpu_reg + 0x3B + 2 * i, v[i]);
            put_be16(mpu_reg + 0x43 + 2 * i, v[4 + i]);
        }
        put_be16(mpu_reg + 0x41, v[3]);
        fprintf(ctl, "ok\n");
    } else if (!strcmp(word, "mag") && sscanf(line, "%*s %d %d %d", v, v + 1, v + 2) == 3) {
        int i, st2 = 0x10; /* BITM: 16-bit output */
        sscanf(line, "%*s %*d %*d %*d %i", &st2);
        for (i = 0; i < 3; i++) {
            ak_reg[0x03 + 2 * i] = (uint8_t)v[i];
            ak_reg[0x04 + 2 * i] = (uint8_t)(v[i] >> 8);
        }
        ak_reg[0x09] = (uint8_t)st2;
        fprintf(ctl, "ok\n");
    } else if (!strcmp(word, "chip") && sscanf(line, "%*s %15s", arg) == 1) {
        unsigned int seed = 1;
        double p = 0;
        chip_present = strcmp(arg, "off") != 0;
        chip_flaky_p = 0;
        if (!strcmp(arg, "flaky") && sscanf(line, "%*s %*s %lf %u", &p, &seed) >= 1) {
            chip_flaky_p = p;
            chip_flaky_state = seed;
        }
        fprintf(ctl, "ok\n");
    } else if (!strcmp(word, "rc") && sscanf(line, "%*s %4095s", arg) == 1) {
        rc_send(arg);
        fprintf(ctl, "ok\n");
    } else if (!strcmp(word, "rcloop") && sscanf(line, "%*s %4095s", arg) == 1) {
        rc_loop_set(arg);
        fprintf(ctl, "ok\n");
    } else if (!strcmp(word, "brownout")) {
        mpu_reset_registers();
        ak_reset_registers();
        fprintf(ctl, "ok\n");
    } else if (!strcmp(word, "reg") && sscanf(line, "%*s %i %i", v, v + 1) == 2) {
        mpu_reg[v[0] & 0x7F] = (uint8_t)v[1];
        fprintf(ctl, "ok\n");
    } else if (!strcmp(word, "state")) {
        report_state();
    } else if (!strcmp(word, "unplug")) {
        pty_close();
        fprintf(ctl, "ok\n");
    } else if (!strcmp(word, "plug")) {
        pty_close();
        pty_open();
        return 1;
    } else if (!strcmp(word, "quit")) {
        return 0;
    } else {
        fprintf(ctl, "error unknown or malformed command: %s", line);
    }
    fflush(ctl);
    return 1;
}

static void on_reset(avr_t *a)
{
    if (mcu_reset)
        mcu_reset(a);
    resets++;
    fprintf(ctl, "reset %.4f\n", now_us());
}

int main(int argc, char **argv)
{
    elf_firmware_t fw;
    char line[4096];
    int i, running = 0;

    ctl = fdopen(dup(1), "w"); /* keep the real stdout for us, send simavr's chatter to stderr */
    dup2(2, 1);
    if (argc < 2) {
        fprintf(stderr, "usage: %s FIRMWARE.elf [--link PATH]\n", argv[0]);
        return 2;
    }
    for (i = 2; i < argc; i++)
        if (!strcmp(argv[i], "--link") && i + 1 < argc)
            link_path = argv[++i];
    memset(&fw, 0, sizeof(fw));
    if (elf_read_firmware(argv[1], &fw) != 0) {
        fprintf(stderr, "cannot read firmware %s\n", argv[1]);
        return 2;
    }
    avr = avr_make_mcu_by_name("atmega328p");
    avr_init(avr);
    avr_load_firmware(avr, &fw);
    avr->frequency = F_CPU;
    avr->log = 1;
    avr->sleep = no_wall_sleep;
    /* simavr re-polls a low INT0/INT1 pin every cycle even with the interrupt disabled; D2 and D3
     * are low outputs here, which would slow the simulation ~100x. */
    avr_extint_set_strict_lvl_trig(avr, 0, 0);
    avr_extint_set_strict_lvl_trig(avr, 1, 0);
    mcu_reset = avr->reset;
    avr->reset = on_reset;
    outbuf = malloc(OUTBUF_MAX);
    mpu_reset_registers();
    ak_reset_registers();
    mpu_busy_until = 0; /* powered up long before the AVR starts */
    connect_all();
    pty_open();
    while (fgets(line, sizeof(line), stdin))
        if (!handle(line, &running))
            break;
    pty_close();
    return 0;
}
