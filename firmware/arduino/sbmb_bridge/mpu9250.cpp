/* MPU-9250 over Wire: register writes and burst reads, no allocation. */
#include <Arduino.h>
#include <Wire.h>
#include <avr/wdt.h>
#include "mpu9250.h"

#define REG_SMPLRT_DIV 0x19
#define REG_CONFIG 0x1A
#define REG_GYRO_CONFIG 0x1B
#define REG_ACCEL_CONFIG 0x1C
#define REG_INT_PIN_CFG 0x37
#define REG_ACCEL_XOUT_H 0x3B
#define REG_PWR_MGMT_1 0x6B
#define REG_WHO_AM_I 0x75
#define AK_WIA 0x00
#define AK_ST1 0x02
#define AK_CNTL1 0x0A
#define AK_ASAX 0x10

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
    return write_reg(s, AK_ADDR, AK_CNTL1, 0x16); /* 16-bit, continuous 100 Hz */
}

uint8_t mpu_init(mpu_state_t *s)
{
    uint8_t who = 0;
    s->imu_ok = 0;
    s->mag_ok = 0;
    s->who_am_i = 0;
    if (!read_regs(s, MPU_ADDR, REG_WHO_AM_I, &who, 1))
        return 0;
    s->who_am_i = who;
    if (who != 0x71 && who != 0x73 && who != 0x70 && who != 0x75)
        return 0;
    if (!write_reg(s, MPU_ADDR, REG_PWR_MGMT_1, 0x80)) /* reset */
        return 0;
    pause_ms(100);
    if (!write_reg(s, MPU_ADDR, REG_PWR_MGMT_1, 0x01) /* PLL clock */
        || !write_reg(s, MPU_ADDR, REG_CONFIG, 0x03)  /* DLPF 41 Hz, 1 kHz internal rate */
        || !write_reg(s, MPU_ADDR, REG_SMPLRT_DIV, 9) /* 100 Hz */
        || !write_reg(s, MPU_ADDR, REG_GYRO_CONFIG, 0x08)  /* +-500 deg/s */
        || !write_reg(s, MPU_ADDR, REG_ACCEL_CONFIG, 0x08) /* +-4 g */
        || !write_reg(s, MPU_ADDR, REG_INT_PIN_CFG, 0x02)) /* bypass: AK8963 on the bus */
        return 0;
    s->imu_ok = 1;
    if (who == 0x71 || who == 0x73)
        s->mag_ok = mag_init(s);
    return 1;
}

static int16_t be16(const uint8_t *b) { return (int16_t)(((uint16_t)b[0] << 8) | b[1]); }
static int16_t le16(const uint8_t *b) { return (int16_t)(((uint16_t)b[1] << 8) | b[0]); }

uint8_t mpu_read_motion(mpu_state_t *s, mpu_sample_t *out)
{
    uint8_t raw[14], i;
    if (!read_regs(s, MPU_ADDR, REG_ACCEL_XOUT_H, raw, 14))
        return 0;
    for (i = 0; i < 3; i++) {
        out->acc[i] = be16(raw + 2 * i);
        out->gyr[i] = be16(raw + 8 + 2 * i);
    }
    out->temp = be16(raw + 6);
    return 1;
}

uint8_t mpu_read_mag(mpu_state_t *s, mpu_sample_t *out)
{
    uint8_t raw[8], i; /* ST1, X, Y, Z little-endian, ST2 (reading ST2 ends the measurement) */
    out->mag_status = 0;
    out->mag[0] = out->mag[1] = out->mag[2] = 0;
    if (!s->mag_ok)
        return 1;
    if (!read_regs(s, AK_ADDR, AK_ST1, raw, 8))
        return 0;
    if (raw[0] & 0x01) {
        for (i = 0; i < 3; i++)
            out->mag[i] = le16(raw + 1 + 2 * i);
        out->mag_status = MAG_NEW | (raw[7] & MAG_OVERFLOW);
    }
    return 1;
}
