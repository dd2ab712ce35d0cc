// The differential-drive robot's firmware on the Arduino Due (thesis Chapter 4): the twr
// core (firmware/core: `make -C firmware due` puts this sketch and the core in its src/
// into firmware/build/due/twr_due/, the folder to open in the Arduino IDE) wired to the Due.
//   Serial1 (pins 18 TX, 19 RX): the HC-05 Bluetooth module, 115200 baud
//   pins 6, 7: the left and right motors' PWM (12-bit, analogWriteResolution(12));
//   pins 8, 9: their directions
//   pins 22, 23 / 24, 25: the left / right encoders' channels A, B (interrupts on both edges)
//   SPI (the SPI header), pin 10 chip select: the MPU9250 (±500 °/s, ±4 g)
// It starts with the virtual twmr's numbers (twr_defaults.h: Table 4.1, the circle).
//   A0, A1: the motors' current sensors (12-bit, analogReadResolution(12))
// setup() is the board's set-up; loop() is one pass of the core's main loop (twr_app_step),
// the one every board runs: the 1 ms reading, the 10 ms attitude and control, the link.
#include <Arduino.h>
#include <SPI.h>

extern "C" {
#include "src/twr_app.h"
#include "src/twr_link.h"
}

static const int PWM_PIN[2] = {6, 7}, DIR_PIN[2] = {8, 9};
static const int ENC_A[2] = {22, 24}, ENC_B[2] = {23, 25};
static const int CS_PIN = 10, CURRENT_PIN[2] = {A0, A1};
static const uint32_t BAUD = 115200;
static const int32_t PWM_TOP = 4095;  // analogWriteResolution(12)

static twr_app_t app;
static volatile int32_t enc[2];

// quadrature decoding: each edge of A or B moves the count by one, its sign from the phase
static void edge(int k)
{
    int a = digitalRead(ENC_A[k]), b = digitalRead(ENC_B[k]);
    static int last[2];
    int state = (a << 1) | b;
    static const int8_t step[16] = {0, -1, 1, 0, 1, 0, 0, -1, -1, 0, 0, 1, 0, 1, -1, 0};
    enc[k] += step[(last[k] << 2) | state];
    last[k] = state;
}
static void edge_left() { edge(0); }
static void edge_right() { edge(1); }

static void mpu_write(uint8_t reg, uint8_t value)
{
    SPI.beginTransaction(SPISettings(1000000, MSBFIRST, SPI_MODE3));
    digitalWrite(CS_PIN, LOW);
    SPI.transfer(reg);
    SPI.transfer(value);
    digitalWrite(CS_PIN, HIGH);
    SPI.endTransaction();
}

// the board interface (twr_board.h) over the Arduino core
static uint32_t b_micros(void *) { return micros(); }
static uint32_t b_cycles(void *) { return micros() * (F_CPU / 1000000u); }  // no DWT on the M3's core here
static size_t b_uart_read(void *, uint8_t *out, size_t cap)
{
    size_t n = 0;
    while (n < cap && Serial1.available() > 0) out[n++] = (uint8_t)Serial1.read();
    return n;
}
static void b_uart_hold(void *) {}
static void b_uart_kick(void *)
{
    uint8_t byte;
    while (Serial1.availableForWrite() > 0 && twr_device_tx_byte(&app.dev, &byte)) Serial1.write(byte);
}
static int b_imu(void *, int16_t gyro[3], int16_t accel[3])
{
    uint8_t b[14];
    SPI.beginTransaction(SPISettings(1000000, MSBFIRST, SPI_MODE3));
    digitalWrite(CS_PIN, LOW);
    SPI.transfer(0x3B | 0x80);  // ACCEL_XOUT_H, read
    for (int k = 0; k < 14; k++) b[k] = SPI.transfer(0);
    digitalWrite(CS_PIN, HIGH);
    SPI.endTransaction();
    for (int k = 0; k < 3; k++) {
        accel[k] = (int16_t)((b[2 * k] << 8) | b[2 * k + 1]);
        gyro[k] = (int16_t)((b[8 + 2 * k] << 8) | b[9 + 2 * k]);
    }
    return 1;
}
static void b_encoders(void *, int32_t counts[2])
{
    noInterrupts();
    counts[0] = enc[0];
    counts[1] = enc[1];
    interrupts();
}
static void b_currents(void *, uint16_t adc[2])
{
    for (int k = 0; k < 2; k++) adc[k] = (uint16_t)analogRead(CURRENT_PIN[k]);
}
static int32_t b_pwm_top(void *) { return PWM_TOP; }
static void b_pwm(void *, int motor, int32_t counts)
{
    digitalWrite(DIR_PIN[motor], counts < 0 ? HIGH : LOW);
    analogWrite(PWM_PIN[motor], (int)(counts < 0 ? -counts : counts));
}
static void b_idle(void *) { b_uart_kick(0); }  // the UART has no TX interrupt here: keep it fed

static twr_board_t board = {0, F_CPU, b_micros, b_cycles, b_uart_read, b_uart_hold, b_uart_kick, b_imu,
                            b_encoders, b_currents, b_pwm_top, b_pwm, b_idle, 0};

void setup()
{
    Serial1.begin(BAUD);
    analogWriteResolution(12);
    analogReadResolution(12);
    for (int k = 0; k < 2; k++) {
        pinMode(DIR_PIN[k], OUTPUT);
        pinMode(ENC_A[k], INPUT_PULLUP);
        pinMode(ENC_B[k], INPUT_PULLUP);
    }
    attachInterrupt(digitalPinToInterrupt(ENC_A[0]), edge_left, CHANGE);
    attachInterrupt(digitalPinToInterrupt(ENC_B[0]), edge_left, CHANGE);
    attachInterrupt(digitalPinToInterrupt(ENC_A[1]), edge_right, CHANGE);
    attachInterrupt(digitalPinToInterrupt(ENC_B[1]), edge_right, CHANGE);
    pinMode(CS_PIN, OUTPUT);
    digitalWrite(CS_PIN, HIGH);
    SPI.begin();
    mpu_write(0x6B, 0x01);  // PWR_MGMT_1: the gyro's PLL
    mpu_write(0x6A, 0x10);  // USER_CTRL: SPI only
    mpu_write(0x1A, 0x01);  // CONFIG: gyro DLPF 184 Hz
    mpu_write(0x1B, 0x08);  // GYRO_CONFIG: ±500 °/s
    mpu_write(0x1C, 0x08);  // ACCEL_CONFIG: ±4 g
    mpu_write(0x1D, 0x01);  // ACCEL_CONFIG2: DLPF 218 Hz (the simulated board's too)
    twr_app_init(&app, &board, TWR_HELLO_ROBOT_TWMR, TWR_HELLO_BOARD_ARDUINO_DUE, 0);  // the core's defaults, hello
}

void loop()
{
    twr_app_step(&app);
}
