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
// micros() is the firmware's clock; loop() runs the 1 ms and 10 ms tasks when they fall due.
#include <Arduino.h>
#include <SPI.h>

extern "C" {
#include "src/twr_defaults.h"
#include "src/twr_device.h"
#include "src/twr_link.h"
#include "src/twr_twmr.h"
}

static const int PWM_PIN[2] = {6, 7}, DIR_PIN[2] = {8, 9};
static const int ENC_A[2] = {22, 24}, ENC_B[2] = {23, 25};
static const int CS_PIN = 10, CURRENT_PIN[2] = {A0, A1};
static const uint32_t BAUD = 115200;
static const float PWM_TOP = 4095.0f;  // analogWriteResolution(12)

static twr_device_t dev;
static twr_twmr_t prog;
static volatile int32_t enc[2];
static uint32_t next_ms, boot_ms;
static unsigned ticks;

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

static void mpu_read(int16_t gyro[3], int16_t accel[3])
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
}

static void send_pending()
{
    uint8_t byte;
    while (Serial1.availableForWrite() > 0 && twr_device_tx_byte(&dev, &byte)) Serial1.write(byte);
}

// the program's messages when their streams fall due
static void telemetry(uint8_t id, uint32_t now, const int16_t gyro[3], const int16_t accel[3])
{
    twr_readings_t r;
    for (int k = 0; k < 3; k++) {
        r.gyro[k] = gyro[k];
        r.accel[k] = accel[k];
    }
    noInterrupts();
    r.encoder[0] = enc[0];
    r.encoder[1] = enc[1];
    interrupts();
    for (int k = 0; k < 2; k++) r.current_adc[k] = (uint16_t)analogRead(CURRENT_PIN[k]);
    r.gyro_fs_dps = TWR_TWMR_GYRO_FS_DPS;
    r.accel_fs_g = TWR_ACCEL_FS_G;
    twr_twmr_send(&prog, &dev, id, &r, now);  // the core's: imu_raw, encoders, motor, attitude, twmr_pose
}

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
    twr_twmr_setup(&prog, &dev, TWR_HELLO_BOARD_ARDUINO_DUE, 0);  // the core's defaults, hello
    next_ms = micros();
}

void loop()
{
    uint8_t rx[64], due[TWR_STREAMS_MAX];
    int16_t gyro[3], accel[3];
    size_t n = 0;
    while (n < sizeof rx && Serial1.available() > 0) rx[n++] = (uint8_t)Serial1.read();
    uint32_t now = micros();
    if (n) {
        twr_event_t ev[TWR_EVENTS_MAX];
        twr_device_rx(&dev, rx, n, now);
        int m = twr_device_events(&dev, ev, TWR_EVENTS_MAX);  // gains, the IMU's model: the program's
        for (int k = 0; k < m; k++) twr_twmr_event(&prog, &dev, &ev[k]);
    }
    if ((int32_t)(now - next_ms) >= 0) {  // the 1 ms task
        next_ms += 1000u;
        mpu_read(gyro, accel);
        twr_twmr_read(&prog, gyro, accel);
        if (boot_ms < TWR_BOOT_STILL_MS && ++boot_ms == TWR_BOOT_STILL_MS) twr_twmr_boot(&prog, TWR_CIRCLE_Q0[2]);
        if (boot_ms >= TWR_BOOT_STILL_MS && ++ticks % 10 == 0) {  // attitude and control, 10 ms
            noInterrupts();
            int32_t left = enc[0], right = enc[1];
            interrupts();
            twr_twmr_control(&prog, &dev, left, right, 0);
        }
        for (int k = 0; k < 2; k++) {
            float duty = dev.duty[k];
            digitalWrite(DIR_PIN[k], duty < 0 ? HIGH : LOW);
            analogWrite(PWM_PIN[k], (int)((duty < 0 ? -duty : duty) * PWM_TOP));
        }
        int due_n = twr_device_tick(&dev, now, due, TWR_STREAMS_MAX);
        for (int k = 0; k < due_n; k++) telemetry(due[k], now, gyro, accel);
    }
    send_pending();
}
