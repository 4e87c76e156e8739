// Drive and steer from the phone (thesis appendix VIII, rebuilt): the HC-05 on the UART at 9600 baud,
// RC-app characters with the semantics of sbmb.hal.bluetooth.RcProtocol:
//   F/B/S drive forward/back/stop (stays until the next command); L/R steer 1 deg per character within
//   40..140 deg; G/I/H/J drive and steer together; 0-9 speed 0-90 %, q 100 %; W/w U/u V/v X/x front
//   lights, back lights, horn, extra on/off; D stop all. Silence for 500 ms (link lost) stops the drive.
// Drive motor on the L293D: EN D6 (PWM, Timer0), IN D7/D8 (the thesis's m1a/m1b). Servo D9 on Timer1
// hardware PWM (544..2400 us for 0..180 deg, 20 ms). Lights D4 (front) D5 (back), horn D12, extra D13.
#include <Arduino.h>
#include <avr/wdt.h>

#define DRIVE_EN 6
#define DRIVE_A 7
#define DRIVE_B 8
#define FRONT_LIGHTS 4
#define BACK_LIGHTS 5
#define HORN 12
#define EXTRA 13
#define STEER_MIN_DEG 40
#define STEER_MAX_DEG 140
#define STEER_CENTRE_DEG 90
#define LINK_TIMEOUT_MS 500

static int8_t direction;    // +1 forward, -1 back, 0 stopped
static uint8_t speed_pct = 100;
static uint8_t steer_deg = STEER_CENTRE_DEG;
static uint8_t link_up;
static uint32_t last_byte_ms;

static void servo_write_deg(uint8_t deg)
{
    OCR1A = (uint16_t)(2 * (544UL + (1856UL * deg + 90) / 180)); // 0.5 us ticks
}

static void drive_apply(void)
{
    uint8_t duty = direction ? (uint8_t)((255U * speed_pct + 50) / 100) : 0;
    digitalWrite(DRIVE_A, direction > 0 ? HIGH : LOW);
    digitalWrite(DRIVE_B, direction < 0 ? HIGH : LOW);
    analogWrite(DRIVE_EN, duty);
}

static void steer(int8_t sign)
{
    int16_t deg = (int16_t)steer_deg + sign;
    if (deg < STEER_MIN_DEG || deg > STEER_MAX_DEG)
        return;
    steer_deg = (uint8_t)deg;
    servo_write_deg(steer_deg);
}

static void command(char c)
{
    switch (c) {
    case 'F': direction = 1; break;
    case 'B': direction = -1; break;
    case 'S': direction = 0; break;
    case 'L': steer(-1); break;
    case 'R': steer(1); break;
    case 'G': direction = 1; steer(-1); break;
    case 'I': direction = 1; steer(1); break;
    case 'H': direction = -1; steer(-1); break;
    case 'J': direction = -1; steer(1); break;
    case 'q': speed_pct = 100; break;
    case 'W': case 'w': digitalWrite(FRONT_LIGHTS, c == 'W'); break;
    case 'U': case 'u': digitalWrite(BACK_LIGHTS, c == 'U'); break;
    case 'V': case 'v': digitalWrite(HORN, c == 'V'); break;
    case 'X': case 'x': digitalWrite(EXTRA, c == 'X'); break;
    case 'D':
        direction = 0;
        digitalWrite(FRONT_LIGHTS, LOW);
        digitalWrite(BACK_LIGHTS, LOW);
        digitalWrite(HORN, LOW);
        digitalWrite(EXTRA, LOW);
        break;
    default:
        if (c >= '0' && c <= '9')
            speed_pct = (uint8_t)(10 * (c - '0'));
        break; // unknown bytes are ignored
    }
}

void setup()
{
    uint8_t outputs[] = {DRIVE_EN, DRIVE_A, DRIVE_B, FRONT_LIGHTS, BACK_LIGHTS, HORN, EXTRA, 9};
    uint8_t i;
    for (i = 0; i < sizeof(outputs); i++) {
        digitalWrite(outputs[i], LOW);
        pinMode(outputs[i], OUTPUT);
    }
    TCCR1B = 0;
    ICR1 = 39999; // 20 ms
    servo_write_deg(steer_deg);
    TCCR1A = _BV(COM1A1) | _BV(WGM11);            // mode 14: fast PWM, TOP = ICR1
    TCCR1B = _BV(WGM13) | _BV(WGM12) | _BV(CS11); // clk/8
    Serial.begin(9600);
    wdt_enable(WDTO_250MS);
}

void loop()
{
    wdt_reset();
    while (Serial.available()) {
        command((char)Serial.read());
        last_byte_ms = millis();
        link_up = 1;
        drive_apply();
    }
    if (link_up && millis() - last_byte_ms > LINK_TIMEOUT_MS) { // link lost: stop the drive
        link_up = 0;
        direction = 0;
        drive_apply();
    }
}
