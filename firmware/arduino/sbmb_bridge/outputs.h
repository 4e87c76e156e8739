/* Actuators: reaction-wheel and drive motors on an L293D, steering servo on Timer1.
 * Wheel: EN1 D3 (OC2B, Timer2 fast PWM 7.8 kHz), IN1 D4, IN2 D2.
 * Drive: EN2 D6 (OC0A, Timer0 fast PWM 977 Hz, shared with millis), IN3 D7, IN4 D8.
 * Servo: D9 (OC1A, Timer1 mode 14, 20 ms period, 0.5 us resolution), 544..2400 us for 0..180 deg. */
#ifndef SBMB_OUTPUTS_H
#define SBMB_OUTPUTS_H
#include <stdint.h>

void outputs_init(void);
void wheel_set(int16_t pwm); /* -255..255, 0 = coast */
void drive_set(int16_t pwm); /* -255..255, 0 = coast */
void servo_set_cdeg(uint16_t cdeg); /* 0..18000 (0.01 deg) */
void motors_off(void);

#endif
