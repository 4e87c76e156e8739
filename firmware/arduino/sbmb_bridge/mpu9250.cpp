/* MPU-9250 over Wire: a register table written, verified and re-checked; burst reads, no allocation. */
#include <Arduino.h>
#include <Wire.h>
#include <avr/wdt.h>
#include "mpu9250.h"

#define REG_SMPLRT_DIV 0x19
#define REG_CONFIG 0x1A
#define REG_GYRO_CONFIG 0x1B
#define REG_ACCEL_CONFIG 0x1C
#define REG_ACCEL_CONFIG2 0x1D
#define REG_INT_PIN_CFG 0x37
#define REG_ACCEL_XOUT_H 0x3B
#define REG_USER_CTRL 0x6A
#define REG_PWR_MGMT_1 0x6B
#define REG_PWR_MGMT_2 0x6C
#define REG_WHO_AM_I 0x75
#define AK_WIA 0x00
#define AK_ST1 0x02
#define AK_CNTL1 0x0A
#define AK_ASAX 0x10
#define AK_MODE_16BIT_100HZ 0x16
#define RESET_TIMEOUT_MS 100 /* the datasheet's longest start-up time */
#define FS_CODE(range, r0, r1, r2) \
    (((range) == (r0) ? 0 : (range) == (r1) ? 1 : (range) == (r2) ? 2 : 3) << 3)
#define GYRO_FS FS_CODE(GYRO_RANGE_DPS, 250, 500, 1000)
#define ACCEL_FS FS_CODE(ACCEL_RANGE_G, 2, 4, 8)

typedef struct {
    uint8_t reg, value;
} reg_cfg_t;

/* Written in this order; every IMU cycle re-checks the scale pair and one more entry. */
static const reg_cfg_t table[] = {
    {REG_PWR_MGMT_1, 0x01},    /* awake, clock from the gyro PLL */
    {REG_PWR_MGMT_2, 0x00},    /* every axis on */
    {REG_CONFIG, 0x03},        /* DLPF 41 Hz, 1 kHz internal rate */
    {REG_SMPLRT_DIV, 0},       /* 1 kHz output: each 10 ms read takes a sample at most 1 ms old */
    {REG_GYRO_CONFIG, GYRO_FS},
    {REG_ACCEL_CONFIG, ACCEL_FS},
    {REG_ACCEL_CONFIG2, 0x03}, /* accel DLPF 44.8 Hz */
    {REG_INT_PIN_CFG, 0x02},   /* bypass: the AK8963 on the bus ... */
    {REG_USER_CTRL, 0x00},     /* ... with the internal I2C master off */
};
#define TABLE_LEN (sizeof(table) / sizeof(table[0]))
static const uint16_t gyro_ranges[4] = {250, 500, 1000, 2000};
static const uint8_t accel_ranges[4] = {2, 4, 8, 16};

static uint8_t write_reg(mpu_state_t *s, uint8_t addr, uint8_t reg, uint8_t value)
{
    uint8_t status;
    Wire.beginTransmission(addr);
    Wire.write(reg);
    Wire.write(value);
    status = Wire.endTransmission();
    if (status)
        s->last_error = status;
    return status == 0;
}

static uint8_t read_regs(mpu_state_t *s, uint8_t addr, uint8_t reg, uint8_t *dst, uint8_t n)
{
    uint8_t status, i;
    Wire.beginTransmission(addr);
    Wire.write(reg);
    status = Wire.endTransmission(false);
    if (status) {
        s->last_error = status;
        return 0;
    }
    if (Wire.requestFrom(addr, n) != n) {
        s->last_error = 5;
        return 0;
    }
    for (i = 0; i < n; i++)
        dst[i] = Wire.read();
    return 1;
}

static void pause_ms(uint8_t ms)
{
    wdt_reset();
    delay(ms);
}

static uint8_t mag_init(mpu_state_t *s)
{
    uint8_t wia = 0;
    if (!read_regs(s, AK_ADDR, AK_WIA, &wia, 1) || wia != 0x48)
        return 0;
    if (!write_reg(s, AK_ADDR, AK_CNTL1, 0x00))
        return 0;
    pause_ms(1);
    if (!write_reg(s, AK_ADDR, AK_CNTL1, 0x0F)) /* fuse ROM access */
        return 0;
    pause_ms(1);
    if (!read_regs(s, AK_ADDR, AK_ASAX, s->asa, 3))
        return 0;
    if (!write_reg(s, AK_ADDR, AK_CNTL1, 0x00)) /* power down before a mode change */
        return 0;
    pause_ms(1);
    return write_reg(s, AK_ADDR, AK_CNTL1, AK_MODE_16BIT_100HZ);
}

static uint8_t configure(mpu_state_t *s)
{
    uint8_t i, got = 0;
    for (i = 0; i < TABLE_LEN; i++)
        if (!write_reg(s, MPU_ADDR, table[i].reg, table[i].value))
            return 0;
    for (i = 0; i < TABLE_LEN; i++) {
        if (!read_regs(s, MPU_ADDR, table[i].reg, &got, 1))
            return 0;
        if (got != table[i].value) {
            s->bad_reg = table[i].reg;
            return 0;
        }
        if (table[i].reg == REG_ACCEL_CONFIG)
            s->accel_range_g = accel_ranges[(got >> 3) & 3];
        if (table[i].reg == REG_GYRO_CONFIG)
            s->gyro_range_dps = gyro_ranges[(got >> 3) & 3];
    }
    return 1;
}

/* H_RESET, then poll every millisecond until WHO_AM_I and PWR_MGMT_1 read their reset values. */
static uint8_t reset_chip(mpu_state_t *s)
{
    uint8_t who = 0, power = 0, ms;
    if (!write_reg(s, MPU_ADDR, REG_PWR_MGMT_1, 0x80))
        return 0;
    for (ms = 0; ms < RESET_TIMEOUT_MS; ms++) {
        pause_ms(1);
        if (read_regs(s, MPU_ADDR, REG_WHO_AM_I, &who, 1) && who == s->who_am_i
            && read_regs(s, MPU_ADDR, REG_PWR_MGMT_1, &power, 1) && power == 0x01)
            return 1;
    }
    return 0;
}

uint8_t mpu_init(mpu_state_t *s)
{
    uint8_t who = 0;
    s->imu_ok = 0;
    s->mag_ok = 0;
    s->who_am_i = 0;
    s->accel_range_g = 0;
    s->gyro_range_dps = 0;
    if (!read_regs(s, MPU_ADDR, REG_WHO_AM_I, &who, 1))
        return 0;
    s->who_am_i = who;
    if (who != 0x71 && who != 0x73 && who != 0x70 && who != 0x75)
        return 0;
    if (!reset_chip(s) || !configure(s))
        return 0;
    s->imu_ok = 1;
    if (who == 0x71 || who == 0x73)
        s->mag_ok = mag_init(s);
    return 1;
}

static int16_t be16(const uint8_t *b) { return (int16_t)(((uint16_t)b[0] << 8) | b[1]); }
static int16_t le16(const uint8_t *b) { return (int16_t)(((uint16_t)b[1] << 8) | b[0]); }
static uint8_t at_limit(int16_t v) { return v == 32767 || v == -32768; }

uint8_t mpu_read_motion(mpu_state_t *s, mpu_sample_t *out)
{
    uint8_t raw[14], i;
    if (!read_regs(s, MPU_ADDR, REG_ACCEL_XOUT_H, raw, 14))
        return 0;
    out->flags = 0;
    for (i = 0; i < 3; i++) {
        out->acc[i] = be16(raw + 2 * i);
        out->gyr[i] = be16(raw + 8 + 2 * i);
        if (at_limit(out->acc[i]))
            out->flags |= ACC_CLIPPED;
        if (at_limit(out->gyr[i]))
            out->flags |= GYR_CLIPPED;
    }
    out->temp = be16(raw + 6);
    return 1;
}

uint8_t mpu_read_mag(mpu_state_t *s, mpu_sample_t *out)
{
    uint8_t raw[8], i; /* ST1, X, Y, Z little-endian, ST2 (reading ST2 ends the measurement) */
    out->flags &= ACC_CLIPPED | GYR_CLIPPED;
    out->mag[0] = out->mag[1] = out->mag[2] = 0;
    if (!s->mag_ok)
        return 1;
    if (!read_regs(s, AK_ADDR, AK_ST1, raw, 8))
        return 0;
    if (raw[0] & 0x01) {
        for (i = 0; i < 3; i++)
            out->mag[i] = le16(raw + 1 + 2 * i);
        out->flags |= MAG_NEW | (raw[7] & MAG_OVERFLOW);
    }
    return 1;
}

static uint8_t check(mpu_state_t *s, uint8_t index)
{
    uint8_t got;
    if (!read_regs(s, MPU_ADDR, table[index].reg, &got, 1))
        return 2;
    if (got != table[index].value) {
        s->bad_reg = table[index].reg;
        return 0;
    }
    return 1;
}

uint8_t mpu_check_scales(mpu_state_t *s)
{
    uint8_t got[2];
    if (!read_regs(s, MPU_ADDR, REG_GYRO_CONFIG, got, 2))
        return 2;
    if (got[0] != GYRO_FS || got[1] != ACCEL_FS) {
        s->bad_reg = got[0] != GYRO_FS ? REG_GYRO_CONFIG : REG_ACCEL_CONFIG;
        return 0;
    }
    return 1;
}

uint8_t mpu_check_next(mpu_state_t *s)
{
    uint8_t result = check(s, s->next_check);
    s->next_check = (s->next_check + 1) % TABLE_LEN;
    return result;
}

uint8_t mpu_check_all(mpu_state_t *s)
{
    uint8_t i, result;
    for (i = 0; i < TABLE_LEN; i++)
        if ((result = check(s, i)) != 1)
            return result;
    return 1;
}

uint8_t mpu_repair(mpu_state_t *s)
{
    uint8_t mode = 0;
    s->repairs++;
    if (!configure(s))
        return 0;
    if (s->mag_ok && (!read_regs(s, AK_ADDR, AK_CNTL1, &mode, 1) || mode != AK_MODE_16BIT_100HZ))
        s->mag_ok = mag_init(s);
    return 1;
}
