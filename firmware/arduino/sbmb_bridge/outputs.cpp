/* Timer-register PWM: duty 0 disconnects the compare output and holds the pin low (a true 0 %). */
#include <Arduino.h>
#include "outputs.h"

#define WHEEL_IN1 4
#define WHEEL_IN2 2
#define DRIVE_IN3 7
#define DRIVE_IN4 8
#define SERVO_MIN_US 544UL
#define SERVO_SPAN_US 1856UL

static void direction(uint8_t pin_a, uint8_t pin_b, int16_t pwm)
{
    digitalWrite(pin_a, pwm > 0 ? HIGH : LOW);
    digitalWrite(pin_b, pwm < 0 ? HIGH : LOW);
}

static uint8_t magnitude(int16_t pwm)
{
    if (pwm < 0)
        pwm = -pwm;
    return pwm > 255 ? 255 : (uint8_t)pwm;
}

void wheel_set(int16_t pwm)
{
    uint8_t duty = magnitude(pwm);
    if (duty == 0)
        TCCR2A &= ~_BV(COM2B1);
    direction(WHEEL_IN1, WHEEL_IN2, pwm);
    OCR2B = duty;
    if (duty)
        TCCR2A |= _BV(COM2B1);
}

void drive_set(int16_t pwm)
{
    uint8_t duty = magnitude(pwm);
    if (duty == 0)
        TCCR0A &= ~_BV(COM0A1);
    direction(DRIVE_IN3, DRIVE_IN4, pwm);
    OCR0A = duty;
    if (duty)
        TCCR0A |= _BV(COM0A1);
}

void servo_set_cdeg(uint16_t cdeg)
{
    uint32_t us = SERVO_MIN_US + (SERVO_SPAN_US * cdeg + 9000UL) / 18000UL;
    OCR1A = (uint16_t)(us * 2); /* 0.5 us ticks */
}

void motors_off(void)
{
    wheel_set(0);
    drive_set(0);
}

void outputs_init(void)
{
    uint8_t pins[] = {3, WHEEL_IN1, WHEEL_IN2, 6, DRIVE_IN3, DRIVE_IN4, 9};
    uint8_t i;
    for (i = 0; i < sizeof(pins); i++) {
        digitalWrite(pins[i], LOW);
        pinMode(pins[i], OUTPUT);
    }
    TCCR2A = _BV(WGM21) | _BV(WGM20); /* fast PWM, TOP 0xFF */
    TCCR2B = _BV(CS21);               /* clk/8: 7.8 kHz */
    TCCR1B = 0;                        /* stopped while TOP and compare are set up */
    ICR1 = 39999;                      /* 20 ms */
    servo_set_cdeg(9000);
    TCCR1A = _BV(COM1A1) | _BV(WGM11); /* mode 14: fast PWM, TOP = ICR1 */
    TCCR1B = _BV(WGM13) | _BV(WGM12) | _BV(CS11); /* clk/8: 0.5 us */
    motors_off();
}
