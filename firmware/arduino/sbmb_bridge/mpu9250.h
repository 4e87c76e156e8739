/* MPU-9250 (accel, gyro, temperature) and its AK8963 magnetometer over Wire, read as raw counts. */
#ifndef SBMB_MPU9250_H
#define SBMB_MPU9250_H
#include <stdint.h>

#define MPU_ADDR 0x68
#define AK_ADDR 0x0C
#define MAG_NEW 0x01      /* mag_status: a fresh magnetometer sample */
#define MAG_OVERFLOW 0x08 /* mag_status: ST2.HOFL, the sample is invalid */

typedef struct {
    int16_t acc[3], temp, gyr[3], mag[3]; /* chip-frame counts: +-4 g, +-500 deg/s, 0.15 uT */
    uint8_t mag_status;
} mpu_sample_t;

typedef struct {
    uint8_t who_am_i; /* 0 when the chip did not answer */
    uint8_t asa[3];   /* AK8963 sensitivity adjustment fuse ROM */
    uint8_t imu_ok, mag_ok;
    uint8_t last_error; /* Wire status of the last failed transfer */
} mpu_state_t;

/* Wakes the chip, 100 Hz sample rate, DLPF 41 Hz, +-500 deg/s, +-4 g, bypass, AK8963 16-bit 100 Hz.
 * Returns 1 when the accel/gyro part answered with a known WHO_AM_I. */
uint8_t mpu_init(mpu_state_t *s);
/* Read one sample in two transfers (the caller serves the UART in between); each returns 0 and sets
 * s->last_error when a transfer failed. */
uint8_t mpu_read_motion(mpu_state_t *s, mpu_sample_t *out);
uint8_t mpu_read_mag(mpu_state_t *s, mpu_sample_t *out);

#endif
