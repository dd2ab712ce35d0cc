/*
 * twr_link.h -- the twr telemetry protocol for the firmware side.
 * GENERATED from link/catalog.py by `python -m twr.link.cheader`; do not edit.
 *
 * Binary frame (little-endian) before COBS stuffing:
 *   version u8 | msg_id u8 | seq u16 | t_us u32 | payload | crc u16
 * crc = CRC-16/CCITT-FALSE over every byte before it followed by the message's
 * schema byte (not transmitted).  The stuffed frame ends with 0x00.
 * Text line: $<name>,<seq>,<t_us>,<fields...>*HHHH\r\n, HHHH = CRC-16/CCITT-FALSE
 * of the bytes between '$' and '*', upper-case hex.
 *
 * C99, no dependency beyond the C standard library.
 */
#ifndef TWR_LINK_H
#define TWR_LINK_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define TWR_PROTOCOL_VERSION 1
#define TWR_MAX_FRAME 256
/* worst-case stuffed size of one frame, delimiter included */
#define TWR_MAX_ENCODED (TWR_MAX_FRAME + TWR_MAX_FRAME / 254 + 2)
#define TWR_MAX_LINE 1024

static inline uint16_t twr_crc16(uint16_t crc, const uint8_t *p, size_t n)
{
    while (n--) {
        crc ^= (uint16_t)(*p++) << 8;
        for (int b = 0; b < 8; b++)
            crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
    }
    return crc;
}

/* COBS-stuff n bytes of in into out and append the 0x00 delimiter.
 * out must hold n + n / 254 + 2 bytes.  Returns the bytes written. */
static inline size_t twr_cobs_encode(const uint8_t *in, size_t n, uint8_t *out)
{
    size_t code_at = 0, o = 1;
    uint8_t code = 1;
    for (size_t i = 0; i < n; i++) {
        if (in[i] == 0) {
            out[code_at] = code; code_at = o++; code = 1;
        } else {
            out[o++] = in[i];
            if (++code == 0xFF) { out[code_at] = code; code_at = o++; code = 1; }
        }
    }
    out[code_at] = code;
    out[o++] = 0;
    return o;
}

/* Undo COBS on one frame (delimiter excluded).  Returns the unstuffed length,
 * or 0 when in is not valid COBS or does not fit in cap bytes. */
static inline size_t twr_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap)
{
    size_t i = 0, o = 0;
    while (i < n) {
        uint8_t code = in[i];
        if (code == 0 || i + code > n) return 0;
        for (size_t k = 1; k < code; k++) { if (o >= cap) return 0; out[o++] = in[i + k]; }
        i += code;
        if (code != 0xFF && i < n) { if (o >= cap) return 0; out[o++] = 0; }
    }
    return o;
}

static inline void twr_put_u16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }
static inline void twr_put_u32(uint8_t *p, uint32_t v) { for (int k = 0; k < 4; k++) p[k] = (uint8_t)(v >> (8 * k)); }
static inline void twr_put_u64(uint8_t *p, uint64_t v) { for (int k = 0; k < 8; k++) p[k] = (uint8_t)(v >> (8 * k)); }
static inline void twr_put_f32(uint8_t *p, float v) { uint32_t u; memcpy(&u, &v, 4); twr_put_u32(p, u); }
static inline void twr_put_f64(uint8_t *p, double v) { uint64_t u; memcpy(&u, &v, 8); twr_put_u64(p, u); }
static inline uint16_t twr_get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static inline uint32_t twr_get_u32(const uint8_t *p) { uint32_t v = 0; for (int k = 3; k >= 0; k--) v = (v << 8) | p[k]; return v; }
static inline uint64_t twr_get_u64(const uint8_t *p) { uint64_t v = 0; for (int k = 7; k >= 0; k--) v = (v << 8) | p[k]; return v; }
static inline float twr_get_f32(const uint8_t *p) { uint32_t u = twr_get_u32(p); float v; memcpy(&v, &u, 4); return v; }
static inline double twr_get_f64(const uint8_t *p) { uint64_t u = twr_get_u64(p); double v; memcpy(&v, &u, 8); return v; }

/* Finish a text line: out holds "$body" of length n; append "*HHHH\r\n" and a NUL.
 * Returns the line length, or -1 when cap is too small. */
static inline int twr_text_finish(char *out, size_t cap, int n)
{
    static const char hex[] = "0123456789ABCDEF";
    if (n < 1 || (size_t)n + 8 > cap) return -1;
    uint16_t c = twr_crc16(0xFFFFu, (const uint8_t *)out + 1, (size_t)(n - 1));
    out[n] = '*';
    for (int k = 0; k < 4; k++) out[n + 1 + k] = hex[(c >> (12 - 4 * k)) & 15];
    out[n + 5] = '\r'; out[n + 6] = '\n'; out[n + 7] = 0;
    return n + 7;
}

static inline const char *twr_label(const char *const *labels, unsigned count, unsigned v)
{
    return v < count ? labels[v] : "?";
}

/* Check one unstuffed frame: returns its msg_id when version, length and CRC
 * are right for a known message, -1 otherwise. */
static inline int twr_check_frame(const uint8_t *raw, size_t n);

/* ---- hello (0x01, device->pc): Sent at boot and on request: who is talking. */
#define TWR_ID_HELLO 0x01
#define TWR_SIZE_HELLO 29  /* unstuffed frame bytes */
#define TWR_SCHEMA_HELLO 0x26
#define TWR_HELLO_ROBOT_TWMR 0
#define TWR_HELLO_ROBOT_TWIP 1
#define TWR_HELLO_ROBOT_MOTOR_RIG 2
static const char *const TWR_HELLO_ROBOT_LABELS[] = {"twmr", "twip", "motor-rig"};
#define TWR_HELLO_BOARD_ARDUINO_DUE 0
#define TWR_HELLO_BOARD_STM32F407 1
#define TWR_HELLO_BOARD_PC 2
static const char *const TWR_HELLO_BOARD_LABELS[] = {"arduino-due", "stm32f407", "pc"};
typedef struct {
    uint8_t robot;  /* robot kind: TWR_*_ROBOT_* */
    uint8_t board;  /* controller board: TWR_*_BOARD_* */
    char firmware[12];  /* firmware version string, NUL-padded */
    uint8_t protocol;  /* protocol version the firmware was built against [-] */
    uint32_t serial;  /* device serial number [-] */
} twr_hello_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_hello(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_hello_t *m)
{
    uint8_t raw[TWR_SIZE_HELLO];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_HELLO;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    raw[i] = (uint8_t)m->robot; i += 1;
    raw[i] = (uint8_t)m->board; i += 1;
    memcpy(raw + i, m->firmware, 12); i += 12;
    raw[i] = (uint8_t)m->protocol; i += 1;
    twr_put_u32(raw + i, m->serial); i += 4;
    uint8_t extra = TWR_SCHEMA_HELLO;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_hello(const uint8_t *raw, twr_hello_t *m)
{
    size_t i = 8;
    m->robot = raw[i]; i += 1;
    m->board = raw[i]; i += 1;
    memcpy(m->firmware, raw + i, 12); i += 12;
    m->protocol = raw[i]; i += 1;
    m->serial = (uint32_t)twr_get_u32(raw + i); i += 4;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_hello(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_hello_t *m)
{
    int n = snprintf(out, cap, "$hello,%u,%lu,%s,%s,%.*s,%u,%lu", (unsigned)seq, (unsigned long)t_us, twr_label(TWR_HELLO_ROBOT_LABELS, 3u, m->robot), twr_label(TWR_HELLO_BOARD_LABELS, 3u, m->board), 12, m->firmware, (unsigned)m->protocol, (unsigned long)m->serial);
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- heartbeat (0x02, device->pc): Liveness, once per system period (100 ms). */
#define TWR_ID_HEARTBEAT 0x02
#define TWR_SIZE_HEARTBEAT 17  /* unstuffed frame bytes */
#define TWR_SCHEMA_HEARTBEAT 0xdd
#define TWR_HEARTBEAT_STATE_IDLE 0
#define TWR_HEARTBEAT_STATE_RUNNING 1
#define TWR_HEARTBEAT_STATE_CALIBRATING 2
#define TWR_HEARTBEAT_STATE_FAULT 3
#define TWR_HEARTBEAT_STATE_WATCHDOG 4
#define TWR_HEARTBEAT_STATE_FALLEN 5
static const char *const TWR_HEARTBEAT_STATE_LABELS[] = {"idle", "running", "calibrating", "fault", "watchdog", "fallen"};
typedef struct {
    float uptime_s;  /* time since boot [s] */
    uint8_t state;  /* device state: TWR_*_STATE_* */
    uint16_t watchdog_ms;  /* command watchdog timeout; motors stop if no command arrives in time [ms] */
} twr_heartbeat_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_heartbeat(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_heartbeat_t *m)
{
    uint8_t raw[TWR_SIZE_HEARTBEAT];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_HEARTBEAT;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    twr_put_f32(raw + i, m->uptime_s); i += 4;
    raw[i] = (uint8_t)m->state; i += 1;
    twr_put_u16(raw + i, m->watchdog_ms); i += 2;
    uint8_t extra = TWR_SCHEMA_HEARTBEAT;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_heartbeat(const uint8_t *raw, twr_heartbeat_t *m)
{
    size_t i = 8;
    m->uptime_s = (float)twr_get_f32(raw + i); i += 4;
    m->state = raw[i]; i += 1;
    m->watchdog_ms = (uint16_t)twr_get_u16(raw + i); i += 2;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_heartbeat(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_heartbeat_t *m)
{
    int n = snprintf(out, cap, "$heartbeat,%u,%lu,%.9g,%s,%u", (unsigned)seq, (unsigned long)t_us, (double)m->uptime_s, twr_label(TWR_HEARTBEAT_STATE_LABELS, 6u, m->state), (unsigned)m->watchdog_ms);
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- imu_raw (0x03, device->pc): Raw MPU9250 gyro and accelerometer counts. */
#define TWR_ID_IMU_RAW 0x03
#define TWR_SIZE_IMU_RAW 25  /* unstuffed frame bytes */
#define TWR_SCHEMA_IMU_RAW 0x8a
typedef struct {
    int16_t gx;  /* gyro x [count] */
    int16_t gy;  /* gyro y [count] */
    int16_t gz;  /* gyro z [count] */
    int16_t ax;  /* accelerometer x [count] */
    int16_t ay;  /* accelerometer y [count] */
    int16_t az;  /* accelerometer z [count] */
    uint16_t gyro_fs_dps;  /* gyro full scale (250, 500, 1000 or 2000) [deg/s] */
    uint8_t accel_fs_g;  /* accelerometer full scale (2, 4, 8 or 16) [g] */
} twr_imu_raw_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_imu_raw(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_imu_raw_t *m)
{
    uint8_t raw[TWR_SIZE_IMU_RAW];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_IMU_RAW;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    twr_put_u16(raw + i, (uint16_t)m->gx); i += 2;
    twr_put_u16(raw + i, (uint16_t)m->gy); i += 2;
    twr_put_u16(raw + i, (uint16_t)m->gz); i += 2;
    twr_put_u16(raw + i, (uint16_t)m->ax); i += 2;
    twr_put_u16(raw + i, (uint16_t)m->ay); i += 2;
    twr_put_u16(raw + i, (uint16_t)m->az); i += 2;
    twr_put_u16(raw + i, m->gyro_fs_dps); i += 2;
    raw[i] = (uint8_t)m->accel_fs_g; i += 1;
    uint8_t extra = TWR_SCHEMA_IMU_RAW;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_imu_raw(const uint8_t *raw, twr_imu_raw_t *m)
{
    size_t i = 8;
    m->gx = (int16_t)twr_get_u16(raw + i); i += 2;
    m->gy = (int16_t)twr_get_u16(raw + i); i += 2;
    m->gz = (int16_t)twr_get_u16(raw + i); i += 2;
    m->ax = (int16_t)twr_get_u16(raw + i); i += 2;
    m->ay = (int16_t)twr_get_u16(raw + i); i += 2;
    m->az = (int16_t)twr_get_u16(raw + i); i += 2;
    m->gyro_fs_dps = (uint16_t)twr_get_u16(raw + i); i += 2;
    m->accel_fs_g = raw[i]; i += 1;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_imu_raw(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_imu_raw_t *m)
{
    int n = snprintf(out, cap, "$imu_raw,%u,%lu,%d,%d,%d,%d,%d,%d,%u,%u", (unsigned)seq, (unsigned long)t_us, (int)m->gx, (int)m->gy, (int)m->gz, (int)m->ax, (int)m->ay, (int)m->az, (unsigned)m->gyro_fs_dps, (unsigned)m->accel_fs_g);
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- encoders (0x04, device->pc): Wheel encoder counts, 1920 per output-shaft revolution. */
#define TWR_ID_ENCODERS 0x04
#define TWR_SIZE_ENCODERS 18  /* unstuffed frame bytes */
#define TWR_SCHEMA_ENCODERS 0x93
typedef struct {
    int32_t left;  /* left wheel encoder count [count] */
    int32_t right;  /* right wheel encoder count [count] */
} twr_encoders_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_encoders(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_encoders_t *m)
{
    uint8_t raw[TWR_SIZE_ENCODERS];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_ENCODERS;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    twr_put_u32(raw + i, (uint32_t)m->left); i += 4;
    twr_put_u32(raw + i, (uint32_t)m->right); i += 4;
    uint8_t extra = TWR_SCHEMA_ENCODERS;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_encoders(const uint8_t *raw, twr_encoders_t *m)
{
    size_t i = 8;
    m->left = (int32_t)twr_get_u32(raw + i); i += 4;
    m->right = (int32_t)twr_get_u32(raw + i); i += 4;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_encoders(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_encoders_t *m)
{
    int n = snprintf(out, cap, "$encoders,%u,%lu,%ld,%ld", (unsigned)seq, (unsigned long)t_us, (long)m->left, (long)m->right);
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- motor (0x05, device->pc): Applied PWM duty and measured armature current of both motors. */
#define TWR_ID_MOTOR 0x05
#define TWR_SIZE_MOTOR 26  /* unstuffed frame bytes */
#define TWR_SCHEMA_MOTOR 0x1d
typedef struct {
    float duty_left;  /* left PWM duty, -1..1 [-] */
    float duty_right;  /* right PWM duty, -1..1 [-] */
    float current_left;  /* left armature current [A] */
    float current_right;  /* right armature current [A] */
} twr_motor_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_motor(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_motor_t *m)
{
    uint8_t raw[TWR_SIZE_MOTOR];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_MOTOR;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    twr_put_f32(raw + i, m->duty_left); i += 4;
    twr_put_f32(raw + i, m->duty_right); i += 4;
    twr_put_f32(raw + i, m->current_left); i += 4;
    twr_put_f32(raw + i, m->current_right); i += 4;
    uint8_t extra = TWR_SCHEMA_MOTOR;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_motor(const uint8_t *raw, twr_motor_t *m)
{
    size_t i = 8;
    m->duty_left = (float)twr_get_f32(raw + i); i += 4;
    m->duty_right = (float)twr_get_f32(raw + i); i += 4;
    m->current_left = (float)twr_get_f32(raw + i); i += 4;
    m->current_right = (float)twr_get_f32(raw + i); i += 4;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_motor(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_motor_t *m)
{
    int n = snprintf(out, cap, "$motor,%u,%lu,%.9g,%.9g,%.9g,%.9g", (unsigned)seq, (unsigned long)t_us, (double)m->duty_left, (double)m->duty_right, (double)m->current_left, (double)m->current_right);
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- motor_sample (0x06, device->pc): One sample of the motor identification rig. */
#define TWR_ID_MOTOR_SAMPLE 0x06
#define TWR_SIZE_MOTOR_SAMPLE 26  /* unstuffed frame bytes */
#define TWR_SCHEMA_MOTOR_SAMPLE 0x68
typedef struct {
    float duty;  /* PWM duty, -1..1 [-] */
    float current;  /* armature current [A] */
    int32_t count;  /* encoder count, 1920 per output-shaft revolution [count] */
    float supply_v;  /* H-bridge supply voltage [V] */
} twr_motor_sample_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_motor_sample(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_motor_sample_t *m)
{
    uint8_t raw[TWR_SIZE_MOTOR_SAMPLE];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_MOTOR_SAMPLE;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    twr_put_f32(raw + i, m->duty); i += 4;
    twr_put_f32(raw + i, m->current); i += 4;
    twr_put_u32(raw + i, (uint32_t)m->count); i += 4;
    twr_put_f32(raw + i, m->supply_v); i += 4;
    uint8_t extra = TWR_SCHEMA_MOTOR_SAMPLE;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_motor_sample(const uint8_t *raw, twr_motor_sample_t *m)
{
    size_t i = 8;
    m->duty = (float)twr_get_f32(raw + i); i += 4;
    m->current = (float)twr_get_f32(raw + i); i += 4;
    m->count = (int32_t)twr_get_u32(raw + i); i += 4;
    m->supply_v = (float)twr_get_f32(raw + i); i += 4;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_motor_sample(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_motor_sample_t *m)
{
    int n = snprintf(out, cap, "$motor_sample,%u,%lu,%.9g,%.9g,%ld,%.9g", (unsigned)seq, (unsigned long)t_us, (double)m->duty, (double)m->current, (long)m->count, (double)m->supply_v);
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- attitude (0x07, device->pc): On-board attitude estimate, sensor to earth (ENU), w first. */
#define TWR_ID_ATTITUDE 0x07
#define TWR_SIZE_ATTITUDE 38  /* unstuffed frame bytes */
#define TWR_SCHEMA_ATTITUDE 0x7e
typedef struct {
    float qw;  /* quaternion w [-] */
    float qx;  /* quaternion x [-] */
    float qy;  /* quaternion y [-] */
    float qz;  /* quaternion z [-] */
    float roll;  /* roll angle [rad] */
    float pitch;  /* pitch angle [rad] */
    float yaw;  /* yaw angle [rad] */
} twr_attitude_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_attitude(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_attitude_t *m)
{
    uint8_t raw[TWR_SIZE_ATTITUDE];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_ATTITUDE;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    twr_put_f32(raw + i, m->qw); i += 4;
    twr_put_f32(raw + i, m->qx); i += 4;
    twr_put_f32(raw + i, m->qy); i += 4;
    twr_put_f32(raw + i, m->qz); i += 4;
    twr_put_f32(raw + i, m->roll); i += 4;
    twr_put_f32(raw + i, m->pitch); i += 4;
    twr_put_f32(raw + i, m->yaw); i += 4;
    uint8_t extra = TWR_SCHEMA_ATTITUDE;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_attitude(const uint8_t *raw, twr_attitude_t *m)
{
    size_t i = 8;
    m->qw = (float)twr_get_f32(raw + i); i += 4;
    m->qx = (float)twr_get_f32(raw + i); i += 4;
    m->qy = (float)twr_get_f32(raw + i); i += 4;
    m->qz = (float)twr_get_f32(raw + i); i += 4;
    m->roll = (float)twr_get_f32(raw + i); i += 4;
    m->pitch = (float)twr_get_f32(raw + i); i += 4;
    m->yaw = (float)twr_get_f32(raw + i); i += 4;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_attitude(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_attitude_t *m)
{
    int n = snprintf(out, cap, "$attitude,%u,%lu,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", (unsigned)seq, (unsigned long)t_us, (double)m->qw, (double)m->qx, (double)m->qy, (double)m->qz, (double)m->roll, (double)m->pitch, (double)m->yaw);
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- twmr_pose (0x08, device->pc): Differential-drive robot pose tracking (thesis eq. 4.18-4.41). */
#define TWR_ID_TWMR_POSE 0x08
#define TWR_SIZE_TWMR_POSE 58  /* unstuffed frame bytes */
#define TWR_SCHEMA_TWMR_POSE 0xcb
typedef struct {
    float x;  /* actual x position x_G [m] */
    float y;  /* actual y position y_G [m] */
    float theta;  /* actual heading [rad] */
    float x_d;  /* desired x position [m] */
    float y_d;  /* desired y position [m] */
    float theta_d;  /* desired heading [rad] */
    float v;  /* actual linear velocity [m/s] */
    float omega;  /* actual angular velocity [rad/s] */
    float v_d;  /* desired linear velocity [m/s] */
    float omega_d;  /* desired angular velocity [rad/s] */
    float u1;  /* SMC output, linear velocity command [m/s] */
    float u2;  /* SMC output, angular velocity command [rad/s] */
} twr_twmr_pose_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_twmr_pose(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_twmr_pose_t *m)
{
    uint8_t raw[TWR_SIZE_TWMR_POSE];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_TWMR_POSE;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    twr_put_f32(raw + i, m->x); i += 4;
    twr_put_f32(raw + i, m->y); i += 4;
    twr_put_f32(raw + i, m->theta); i += 4;
    twr_put_f32(raw + i, m->x_d); i += 4;
    twr_put_f32(raw + i, m->y_d); i += 4;
    twr_put_f32(raw + i, m->theta_d); i += 4;
    twr_put_f32(raw + i, m->v); i += 4;
    twr_put_f32(raw + i, m->omega); i += 4;
    twr_put_f32(raw + i, m->v_d); i += 4;
    twr_put_f32(raw + i, m->omega_d); i += 4;
    twr_put_f32(raw + i, m->u1); i += 4;
    twr_put_f32(raw + i, m->u2); i += 4;
    uint8_t extra = TWR_SCHEMA_TWMR_POSE;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_twmr_pose(const uint8_t *raw, twr_twmr_pose_t *m)
{
    size_t i = 8;
    m->x = (float)twr_get_f32(raw + i); i += 4;
    m->y = (float)twr_get_f32(raw + i); i += 4;
    m->theta = (float)twr_get_f32(raw + i); i += 4;
    m->x_d = (float)twr_get_f32(raw + i); i += 4;
    m->y_d = (float)twr_get_f32(raw + i); i += 4;
    m->theta_d = (float)twr_get_f32(raw + i); i += 4;
    m->v = (float)twr_get_f32(raw + i); i += 4;
    m->omega = (float)twr_get_f32(raw + i); i += 4;
    m->v_d = (float)twr_get_f32(raw + i); i += 4;
    m->omega_d = (float)twr_get_f32(raw + i); i += 4;
    m->u1 = (float)twr_get_f32(raw + i); i += 4;
    m->u2 = (float)twr_get_f32(raw + i); i += 4;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_twmr_pose(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_twmr_pose_t *m)
{
    int n = snprintf(out, cap, "$twmr_pose,%u,%lu,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", (unsigned)seq, (unsigned long)t_us, (double)m->x, (double)m->y, (double)m->theta, (double)m->x_d, (double)m->y_d, (double)m->theta_d, (double)m->v, (double)m->omega, (double)m->v_d, (double)m->omega_d, (double)m->u1, (double)m->u2);
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- twip_state (0x09, device->pc): Inverted pendulum state and SMC output (thesis eq. 5.3, 5.29). */
#define TWR_ID_TWIP_STATE 0x09
#define TWR_SIZE_TWIP_STATE 34  /* unstuffed frame bytes */
#define TWR_SCHEMA_TWIP_STATE 0xd2
typedef struct {
    float x1;  /* wheel angle Psi_W [rad] */
    float x2;  /* wheel angular rate [rad/s] */
    float x3;  /* pitch angle theta_p [rad] */
    float x4;  /* pitch rate [rad/s] */
    float sigma;  /* sliding (switching) function value [-] */
    float u;  /* control torque [N*m] */
} twr_twip_state_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_twip_state(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_twip_state_t *m)
{
    uint8_t raw[TWR_SIZE_TWIP_STATE];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_TWIP_STATE;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    twr_put_f32(raw + i, m->x1); i += 4;
    twr_put_f32(raw + i, m->x2); i += 4;
    twr_put_f32(raw + i, m->x3); i += 4;
    twr_put_f32(raw + i, m->x4); i += 4;
    twr_put_f32(raw + i, m->sigma); i += 4;
    twr_put_f32(raw + i, m->u); i += 4;
    uint8_t extra = TWR_SCHEMA_TWIP_STATE;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_twip_state(const uint8_t *raw, twr_twip_state_t *m)
{
    size_t i = 8;
    m->x1 = (float)twr_get_f32(raw + i); i += 4;
    m->x2 = (float)twr_get_f32(raw + i); i += 4;
    m->x3 = (float)twr_get_f32(raw + i); i += 4;
    m->x4 = (float)twr_get_f32(raw + i); i += 4;
    m->sigma = (float)twr_get_f32(raw + i); i += 4;
    m->u = (float)twr_get_f32(raw + i); i += 4;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_twip_state(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_twip_state_t *m)
{
    int n = snprintf(out, cap, "$twip_state,%u,%lu,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", (unsigned)seq, (unsigned long)t_us, (double)m->x1, (double)m->x2, (double)m->x3, (double)m->x4, (double)m->sigma, (double)m->u);
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- system (0x0a, device->pc): CPU load and per-task utilisation of the cooperative RTOS (thesis 5.4). */
#define TWR_ID_SYSTEM 0x0a
#define TWR_SIZE_SYSTEM 42  /* unstuffed frame bytes */
#define TWR_SCHEMA_SYSTEM 0x6d
typedef struct {
    float cpu_load;  /* fraction of CPU time busy, 0..1 [-] */
    float task_gyro;  /* utilisation of the 125 us gyro task, 0..1 [-] */
    float task_accel;  /* utilisation of the 1 ms accelerometer task, 0..1 [-] */
    float task_attitude;  /* utilisation of the 10 ms attitude task, 0..1 [-] */
    float task_control;  /* utilisation of the 10 ms control task, 0..1 [-] */
    float task_telemetry;  /* utilisation of the 50 ms telemetry task, 0..1 [-] */
    float task_system;  /* utilisation of the 100 ms system task, 0..1 [-] */
    uint32_t overruns;  /* task deadline overruns since boot [count] */
} twr_system_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_system(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_system_t *m)
{
    uint8_t raw[TWR_SIZE_SYSTEM];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_SYSTEM;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    twr_put_f32(raw + i, m->cpu_load); i += 4;
    twr_put_f32(raw + i, m->task_gyro); i += 4;
    twr_put_f32(raw + i, m->task_accel); i += 4;
    twr_put_f32(raw + i, m->task_attitude); i += 4;
    twr_put_f32(raw + i, m->task_control); i += 4;
    twr_put_f32(raw + i, m->task_telemetry); i += 4;
    twr_put_f32(raw + i, m->task_system); i += 4;
    twr_put_u32(raw + i, m->overruns); i += 4;
    uint8_t extra = TWR_SCHEMA_SYSTEM;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_system(const uint8_t *raw, twr_system_t *m)
{
    size_t i = 8;
    m->cpu_load = (float)twr_get_f32(raw + i); i += 4;
    m->task_gyro = (float)twr_get_f32(raw + i); i += 4;
    m->task_accel = (float)twr_get_f32(raw + i); i += 4;
    m->task_attitude = (float)twr_get_f32(raw + i); i += 4;
    m->task_control = (float)twr_get_f32(raw + i); i += 4;
    m->task_telemetry = (float)twr_get_f32(raw + i); i += 4;
    m->task_system = (float)twr_get_f32(raw + i); i += 4;
    m->overruns = (uint32_t)twr_get_u32(raw + i); i += 4;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_system(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_system_t *m)
{
    int n = snprintf(out, cap, "$system,%u,%lu,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%lu", (unsigned)seq, (unsigned long)t_us, (double)m->cpu_load, (double)m->task_gyro, (double)m->task_accel, (double)m->task_attitude, (double)m->task_control, (double)m->task_telemetry, (double)m->task_system, (unsigned long)m->overruns);
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- device_stats (0x0b, device->pc): Link health as seen by the device. */
#define TWR_ID_DEVICE_STATS 0x0b
#define TWR_SIZE_DEVICE_STATS 26  /* unstuffed frame bytes */
#define TWR_SCHEMA_DEVICE_STATS 0x04
typedef struct {
    uint32_t frames_sent;  /* frames sent since boot [count] */
    uint32_t frames_dropped;  /* frames dropped because the TX buffer was full [count] */
    uint32_t watchdog_trips;  /* command watchdog expiries since boot [count] */
    uint32_t rx_errors;  /* received commands rejected (CRC, unknown id) [count] */
} twr_device_stats_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_device_stats(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_device_stats_t *m)
{
    uint8_t raw[TWR_SIZE_DEVICE_STATS];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_DEVICE_STATS;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    twr_put_u32(raw + i, m->frames_sent); i += 4;
    twr_put_u32(raw + i, m->frames_dropped); i += 4;
    twr_put_u32(raw + i, m->watchdog_trips); i += 4;
    twr_put_u32(raw + i, m->rx_errors); i += 4;
    uint8_t extra = TWR_SCHEMA_DEVICE_STATS;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_device_stats(const uint8_t *raw, twr_device_stats_t *m)
{
    size_t i = 8;
    m->frames_sent = (uint32_t)twr_get_u32(raw + i); i += 4;
    m->frames_dropped = (uint32_t)twr_get_u32(raw + i); i += 4;
    m->watchdog_trips = (uint32_t)twr_get_u32(raw + i); i += 4;
    m->rx_errors = (uint32_t)twr_get_u32(raw + i); i += 4;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_device_stats(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_device_stats_t *m)
{
    int n = snprintf(out, cap, "$device_stats,%u,%lu,%lu,%lu,%lu,%lu", (unsigned)seq, (unsigned long)t_us, (unsigned long)m->frames_sent, (unsigned long)m->frames_dropped, (unsigned long)m->watchdog_trips, (unsigned long)m->rx_errors);
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- pong (0x0c, device->pc): Reply to ping; echoes its nonce and PC time. */
#define TWR_ID_PONG 0x0c
#define TWR_SIZE_PONG 22  /* unstuffed frame bytes */
#define TWR_SCHEMA_PONG 0x75
typedef struct {
    uint32_t nonce;  /* nonce of the ping [-] */
    uint64_t pc_t_us;  /* PC time carried by the ping [us] */
} twr_pong_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_pong(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_pong_t *m)
{
    uint8_t raw[TWR_SIZE_PONG];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_PONG;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    twr_put_u32(raw + i, m->nonce); i += 4;
    twr_put_u64(raw + i, m->pc_t_us); i += 8;
    uint8_t extra = TWR_SCHEMA_PONG;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_pong(const uint8_t *raw, twr_pong_t *m)
{
    size_t i = 8;
    m->nonce = (uint32_t)twr_get_u32(raw + i); i += 4;
    m->pc_t_us = (uint64_t)twr_get_u64(raw + i); i += 8;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_pong(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_pong_t *m)
{
    int n = snprintf(out, cap, "$pong,%u,%lu,%lu,%llu", (unsigned)seq, (unsigned long)t_us, (unsigned long)m->nonce, (unsigned long long)m->pc_t_us);
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- ack (0x0d, device->pc): Reply to a PC->device command. */
#define TWR_ID_ACK 0x0d
#define TWR_SIZE_ACK 14  /* unstuffed frame bytes */
#define TWR_SCHEMA_ACK 0x20
#define TWR_ACK_STATUS_OK 0
#define TWR_ACK_STATUS_REJECTED 1
#define TWR_ACK_STATUS_BAD_VALUE 2
#define TWR_ACK_STATUS_UNSUPPORTED 3
static const char *const TWR_ACK_STATUS_LABELS[] = {"ok", "rejected", "bad_value", "unsupported"};
typedef struct {
    uint8_t cmd_id;  /* id of the command acknowledged [-] */
    uint16_t cmd_seq;  /* seq of the command acknowledged [-] */
    uint8_t status;  /* outcome: TWR_*_STATUS_* */
} twr_ack_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_ack(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_ack_t *m)
{
    uint8_t raw[TWR_SIZE_ACK];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_ACK;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    raw[i] = (uint8_t)m->cmd_id; i += 1;
    twr_put_u16(raw + i, m->cmd_seq); i += 2;
    raw[i] = (uint8_t)m->status; i += 1;
    uint8_t extra = TWR_SCHEMA_ACK;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_ack(const uint8_t *raw, twr_ack_t *m)
{
    size_t i = 8;
    m->cmd_id = raw[i]; i += 1;
    m->cmd_seq = (uint16_t)twr_get_u16(raw + i); i += 2;
    m->status = raw[i]; i += 1;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_ack(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_ack_t *m)
{
    int n = snprintf(out, cap, "$ack,%u,%lu,%u,%u,%s", (unsigned)seq, (unsigned long)t_us, (unsigned)m->cmd_id, (unsigned)m->cmd_seq, twr_label(TWR_ACK_STATUS_LABELS, 4u, m->status));
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- ping (0x40, pc->device): Round-trip probe; the device answers with pong (nonce 0: hello, then pong). */
#define TWR_ID_PING 0x40
#define TWR_SIZE_PING 22  /* unstuffed frame bytes */
#define TWR_SCHEMA_PING 0xd6
typedef struct {
    uint32_t nonce;  /* number echoed back; 0 also requests hello [-] */
    uint64_t pc_t_us;  /* PC time when sent [us] */
} twr_ping_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_ping(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_ping_t *m)
{
    uint8_t raw[TWR_SIZE_PING];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_PING;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    twr_put_u32(raw + i, m->nonce); i += 4;
    twr_put_u64(raw + i, m->pc_t_us); i += 8;
    uint8_t extra = TWR_SCHEMA_PING;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_ping(const uint8_t *raw, twr_ping_t *m)
{
    size_t i = 8;
    m->nonce = (uint32_t)twr_get_u32(raw + i); i += 4;
    m->pc_t_us = (uint64_t)twr_get_u64(raw + i); i += 8;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_ping(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_ping_t *m)
{
    int n = snprintf(out, cap, "$ping,%u,%lu,%lu,%llu", (unsigned)seq, (unsigned long)t_us, (unsigned long)m->nonce, (unsigned long long)m->pc_t_us);
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- set_mode (0x41, pc->device): Change the device mode. */
#define TWR_ID_SET_MODE 0x41
#define TWR_SIZE_SET_MODE 12  /* unstuffed frame bytes */
#define TWR_SCHEMA_SET_MODE 0x80
#define TWR_SET_MODE_MODE_IDLE 0
#define TWR_SET_MODE_MODE_RUN 1
#define TWR_SET_MODE_MODE_CALIBRATE 2
#define TWR_SET_MODE_MODE_MOTOR_TEST 3
static const char *const TWR_SET_MODE_MODE_LABELS[] = {"idle", "run", "calibrate", "motor_test"};
#define TWR_SET_MODE_CONTROLLER_SMC 0
#define TWR_SET_MODE_CONTROLLER_SOFC 1
#define TWR_SET_MODE_CONTROLLER_PID 2
static const char *const TWR_SET_MODE_CONTROLLER_LABELS[] = {"smc", "sofc", "pid"};
typedef struct {
    uint8_t mode;  /* requested mode: TWR_*_MODE_* */
    uint8_t controller;  /* the control law: smc (twip 5.41, twmr 4.41), sofc (twip: the static output feedback SMC of Chapter 6) or pid (twmr: the PID baseline of Section 4.5); a robot without the law keeps its own: TWR_*_CONTROLLER_* */
} twr_set_mode_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_set_mode(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_set_mode_t *m)
{
    uint8_t raw[TWR_SIZE_SET_MODE];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_SET_MODE;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    raw[i] = (uint8_t)m->mode; i += 1;
    raw[i] = (uint8_t)m->controller; i += 1;
    uint8_t extra = TWR_SCHEMA_SET_MODE;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_set_mode(const uint8_t *raw, twr_set_mode_t *m)
{
    size_t i = 8;
    m->mode = raw[i]; i += 1;
    m->controller = raw[i]; i += 1;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_set_mode(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_set_mode_t *m)
{
    int n = snprintf(out, cap, "$set_mode,%u,%lu,%s,%s", (unsigned)seq, (unsigned long)t_us, twr_label(TWR_SET_MODE_MODE_LABELS, 4u, m->mode), twr_label(TWR_SET_MODE_CONTROLLER_LABELS, 3u, m->controller));
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- set_duty (0x42, pc->device): Open-loop PWM duty; also feeds the command watchdog. */
#define TWR_ID_SET_DUTY 0x42
#define TWR_SIZE_SET_DUTY 18  /* unstuffed frame bytes */
#define TWR_SCHEMA_SET_DUTY 0x32
typedef struct {
    float duty_left;  /* left (or rig) PWM duty, -1..1 [-] */
    float duty_right;  /* right PWM duty, -1..1 [-] */
} twr_set_duty_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_set_duty(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_set_duty_t *m)
{
    uint8_t raw[TWR_SIZE_SET_DUTY];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_SET_DUTY;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    twr_put_f32(raw + i, m->duty_left); i += 4;
    twr_put_f32(raw + i, m->duty_right); i += 4;
    uint8_t extra = TWR_SCHEMA_SET_DUTY;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_set_duty(const uint8_t *raw, twr_set_duty_t *m)
{
    size_t i = 8;
    m->duty_left = (float)twr_get_f32(raw + i); i += 4;
    m->duty_right = (float)twr_get_f32(raw + i); i += 4;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_set_duty(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_set_duty_t *m)
{
    int n = snprintf(out, cap, "$set_duty,%u,%lu,%.9g,%.9g", (unsigned)seq, (unsigned long)t_us, (double)m->duty_left, (double)m->duty_right);
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- set_stream_rate (0x43, pc->device): Set how often one message is streamed (0 stops it). */
#define TWR_ID_SET_STREAM_RATE 0x43
#define TWR_SIZE_SET_STREAM_RATE 15  /* unstuffed frame bytes */
#define TWR_SCHEMA_SET_STREAM_RATE 0x66
typedef struct {
    uint8_t msg_id;  /* id of the streamed message [-] */
    float rate_hz;  /* stream rate [Hz] */
} twr_set_stream_rate_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_set_stream_rate(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_set_stream_rate_t *m)
{
    uint8_t raw[TWR_SIZE_SET_STREAM_RATE];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_SET_STREAM_RATE;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    raw[i] = (uint8_t)m->msg_id; i += 1;
    twr_put_f32(raw + i, m->rate_hz); i += 4;
    uint8_t extra = TWR_SCHEMA_SET_STREAM_RATE;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_set_stream_rate(const uint8_t *raw, twr_set_stream_rate_t *m)
{
    size_t i = 8;
    m->msg_id = raw[i]; i += 1;
    m->rate_hz = (float)twr_get_f32(raw + i); i += 4;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_set_stream_rate(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_set_stream_rate_t *m)
{
    int n = snprintf(out, cap, "$set_stream_rate,%u,%lu,%u,%.9g", (unsigned)seq, (unsigned long)t_us, (unsigned)m->msg_id, (double)m->rate_hz);
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- set_calibration (0x44, pc->device): IMU sensor error model (imu_tk: x = T K (raw - b)) and the gyro biquad. */
#define TWR_ID_SET_CALIBRATION 0x44
#define TWR_SIZE_SET_CALIBRATION 114  /* unstuffed frame bytes */
#define TWR_SCHEMA_SET_CALIBRATION 0x71
typedef struct {
    float acc_scale_x;  /* accelerometer scale x [(m/s^2)/count] */
    float acc_scale_y;  /* accelerometer scale y [(m/s^2)/count] */
    float acc_scale_z;  /* accelerometer scale z [(m/s^2)/count] */
    float acc_mis_yz;  /* accelerometer misalignment, y axis about z [rad] */
    float acc_mis_zy;  /* accelerometer misalignment, z axis about y [rad] */
    float acc_mis_zx;  /* accelerometer misalignment, z axis about x [rad] */
    float acc_bias_x;  /* accelerometer bias x [count] */
    float acc_bias_y;  /* accelerometer bias y [count] */
    float acc_bias_z;  /* accelerometer bias z [count] */
    float gyro_scale_x;  /* gyro scale x [(rad/s)/count] */
    float gyro_scale_y;  /* gyro scale y [(rad/s)/count] */
    float gyro_scale_z;  /* gyro scale z [(rad/s)/count] */
    float gyro_mis_yz;  /* gyro misalignment, y axis about z [rad] */
    float gyro_mis_zy;  /* gyro misalignment, z axis about y [rad] */
    float gyro_mis_xz;  /* gyro misalignment, x axis about z [rad] */
    float gyro_mis_zx;  /* gyro misalignment, z axis about x [rad] */
    float gyro_mis_xy;  /* gyro misalignment, x axis about y [rad] */
    float gyro_mis_yx;  /* gyro misalignment, y axis about x [rad] */
    float gyro_bias_x;  /* gyro bias x [count] */
    float gyro_bias_y;  /* gyro bias y [count] */
    float gyro_bias_z;  /* gyro bias z [count] */
    float bq_b0;  /* biquad numerator b0 [-] */
    float bq_b1;  /* biquad numerator b1 [-] */
    float bq_b2;  /* biquad numerator b2 [-] */
    float bq_a1;  /* biquad denominator a1 (a0 = 1) [-] */
    float bq_a2;  /* biquad denominator a2 [-] */
} twr_set_calibration_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_set_calibration(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_set_calibration_t *m)
{
    uint8_t raw[TWR_SIZE_SET_CALIBRATION];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_SET_CALIBRATION;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    twr_put_f32(raw + i, m->acc_scale_x); i += 4;
    twr_put_f32(raw + i, m->acc_scale_y); i += 4;
    twr_put_f32(raw + i, m->acc_scale_z); i += 4;
    twr_put_f32(raw + i, m->acc_mis_yz); i += 4;
    twr_put_f32(raw + i, m->acc_mis_zy); i += 4;
    twr_put_f32(raw + i, m->acc_mis_zx); i += 4;
    twr_put_f32(raw + i, m->acc_bias_x); i += 4;
    twr_put_f32(raw + i, m->acc_bias_y); i += 4;
    twr_put_f32(raw + i, m->acc_bias_z); i += 4;
    twr_put_f32(raw + i, m->gyro_scale_x); i += 4;
    twr_put_f32(raw + i, m->gyro_scale_y); i += 4;
    twr_put_f32(raw + i, m->gyro_scale_z); i += 4;
    twr_put_f32(raw + i, m->gyro_mis_yz); i += 4;
    twr_put_f32(raw + i, m->gyro_mis_zy); i += 4;
    twr_put_f32(raw + i, m->gyro_mis_xz); i += 4;
    twr_put_f32(raw + i, m->gyro_mis_zx); i += 4;
    twr_put_f32(raw + i, m->gyro_mis_xy); i += 4;
    twr_put_f32(raw + i, m->gyro_mis_yx); i += 4;
    twr_put_f32(raw + i, m->gyro_bias_x); i += 4;
    twr_put_f32(raw + i, m->gyro_bias_y); i += 4;
    twr_put_f32(raw + i, m->gyro_bias_z); i += 4;
    twr_put_f32(raw + i, m->bq_b0); i += 4;
    twr_put_f32(raw + i, m->bq_b1); i += 4;
    twr_put_f32(raw + i, m->bq_b2); i += 4;
    twr_put_f32(raw + i, m->bq_a1); i += 4;
    twr_put_f32(raw + i, m->bq_a2); i += 4;
    uint8_t extra = TWR_SCHEMA_SET_CALIBRATION;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_set_calibration(const uint8_t *raw, twr_set_calibration_t *m)
{
    size_t i = 8;
    m->acc_scale_x = (float)twr_get_f32(raw + i); i += 4;
    m->acc_scale_y = (float)twr_get_f32(raw + i); i += 4;
    m->acc_scale_z = (float)twr_get_f32(raw + i); i += 4;
    m->acc_mis_yz = (float)twr_get_f32(raw + i); i += 4;
    m->acc_mis_zy = (float)twr_get_f32(raw + i); i += 4;
    m->acc_mis_zx = (float)twr_get_f32(raw + i); i += 4;
    m->acc_bias_x = (float)twr_get_f32(raw + i); i += 4;
    m->acc_bias_y = (float)twr_get_f32(raw + i); i += 4;
    m->acc_bias_z = (float)twr_get_f32(raw + i); i += 4;
    m->gyro_scale_x = (float)twr_get_f32(raw + i); i += 4;
    m->gyro_scale_y = (float)twr_get_f32(raw + i); i += 4;
    m->gyro_scale_z = (float)twr_get_f32(raw + i); i += 4;
    m->gyro_mis_yz = (float)twr_get_f32(raw + i); i += 4;
    m->gyro_mis_zy = (float)twr_get_f32(raw + i); i += 4;
    m->gyro_mis_xz = (float)twr_get_f32(raw + i); i += 4;
    m->gyro_mis_zx = (float)twr_get_f32(raw + i); i += 4;
    m->gyro_mis_xy = (float)twr_get_f32(raw + i); i += 4;
    m->gyro_mis_yx = (float)twr_get_f32(raw + i); i += 4;
    m->gyro_bias_x = (float)twr_get_f32(raw + i); i += 4;
    m->gyro_bias_y = (float)twr_get_f32(raw + i); i += 4;
    m->gyro_bias_z = (float)twr_get_f32(raw + i); i += 4;
    m->bq_b0 = (float)twr_get_f32(raw + i); i += 4;
    m->bq_b1 = (float)twr_get_f32(raw + i); i += 4;
    m->bq_b2 = (float)twr_get_f32(raw + i); i += 4;
    m->bq_a1 = (float)twr_get_f32(raw + i); i += 4;
    m->bq_a2 = (float)twr_get_f32(raw + i); i += 4;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_set_calibration(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_set_calibration_t *m)
{
    int n = snprintf(out, cap, "$set_calibration,%u,%lu,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", (unsigned)seq, (unsigned long)t_us, (double)m->acc_scale_x, (double)m->acc_scale_y, (double)m->acc_scale_z, (double)m->acc_mis_yz, (double)m->acc_mis_zy, (double)m->acc_mis_zx, (double)m->acc_bias_x, (double)m->acc_bias_y, (double)m->acc_bias_z, (double)m->gyro_scale_x, (double)m->gyro_scale_y, (double)m->gyro_scale_z, (double)m->gyro_mis_yz, (double)m->gyro_mis_zy, (double)m->gyro_mis_xz, (double)m->gyro_mis_zx, (double)m->gyro_mis_xy, (double)m->gyro_mis_yx, (double)m->gyro_bias_x, (double)m->gyro_bias_y, (double)m->gyro_bias_z, (double)m->bq_b0, (double)m->bq_b1, (double)m->bq_b2, (double)m->bq_a1, (double)m->bq_a2);
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

/* ---- set_gains (0x45, pc->device): Controller gains (thesis Table 4.1, Section 5.5). */
#define TWR_ID_SET_GAINS 0x45
#define TWR_SIZE_SET_GAINS 51  /* unstuffed frame bytes */
#define TWR_SCHEMA_SET_GAINS 0x67
#define TWR_SET_GAINS_CONTROLLER_TWMR_SMC 0
#define TWR_SET_GAINS_CONTROLLER_TWIP_SMC 1
#define TWR_SET_GAINS_CONTROLLER_PID 2
static const char *const TWR_SET_GAINS_CONTROLLER_LABELS[] = {"twmr_smc", "twip_smc", "pid"};
typedef struct {
    uint8_t controller;  /* which controller the gains are for: TWR_*_CONTROLLER_* */
    float k1;  /* TWMR sliding surface gain K1 [-] */
    float k2;  /* TWMR sliding surface gain K2 [-] */
    float rho;  /* reaching gain rho [-] */
    float delta;  /* TWMR boundary layer width delta [-] */
    float delta1;  /* TWIP sliding surface coefficient delta1 [-] */
    float delta2;  /* TWIP sliding surface coefficient delta2 [-] */
    float delta3;  /* TWIP sliding surface coefficient delta3 [-] */
    float kp;  /* PID proportional gain [-] */
    float ki;  /* PID integral gain [-] */
    float kd;  /* PID derivative gain [-] */
} twr_set_gains_t;
/* Write one stuffed frame with its delimiter to out (TWR_MAX_ENCODED bytes); returns its length. */
static inline size_t twr_pack_set_gains(uint8_t *out, uint16_t seq, uint32_t t_us, const twr_set_gains_t *m)
{
    uint8_t raw[TWR_SIZE_SET_GAINS];
    size_t i = 8;
    raw[0] = TWR_PROTOCOL_VERSION; raw[1] = TWR_ID_SET_GAINS;
    twr_put_u16(raw + 2, seq); twr_put_u32(raw + 4, t_us);
    raw[i] = (uint8_t)m->controller; i += 1;
    twr_put_f32(raw + i, m->k1); i += 4;
    twr_put_f32(raw + i, m->k2); i += 4;
    twr_put_f32(raw + i, m->rho); i += 4;
    twr_put_f32(raw + i, m->delta); i += 4;
    twr_put_f32(raw + i, m->delta1); i += 4;
    twr_put_f32(raw + i, m->delta2); i += 4;
    twr_put_f32(raw + i, m->delta3); i += 4;
    twr_put_f32(raw + i, m->kp); i += 4;
    twr_put_f32(raw + i, m->ki); i += 4;
    twr_put_f32(raw + i, m->kd); i += 4;
    uint8_t extra = TWR_SCHEMA_SET_GAINS;
    twr_put_u16(raw + i, twr_crc16(twr_crc16(0xFFFF, raw, i), &extra, 1));
    return twr_cobs_encode(raw, i + 2, out);
}
/* Read the fields of an unstuffed frame that twr_check_frame() accepted. */
static inline void twr_unpack_set_gains(const uint8_t *raw, twr_set_gains_t *m)
{
    size_t i = 8;
    m->controller = raw[i]; i += 1;
    m->k1 = (float)twr_get_f32(raw + i); i += 4;
    m->k2 = (float)twr_get_f32(raw + i); i += 4;
    m->rho = (float)twr_get_f32(raw + i); i += 4;
    m->delta = (float)twr_get_f32(raw + i); i += 4;
    m->delta1 = (float)twr_get_f32(raw + i); i += 4;
    m->delta2 = (float)twr_get_f32(raw + i); i += 4;
    m->delta3 = (float)twr_get_f32(raw + i); i += 4;
    m->kp = (float)twr_get_f32(raw + i); i += 4;
    m->ki = (float)twr_get_f32(raw + i); i += 4;
    m->kd = (float)twr_get_f32(raw + i); i += 4;
    (void)i;
}
/* Write one NUL-terminated text line with CRLF to out; returns its length or -1. */
static inline int twr_text_set_gains(char *out, size_t cap, uint16_t seq, uint32_t t_us, const twr_set_gains_t *m)
{
    int n = snprintf(out, cap, "$set_gains,%u,%lu,%s,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", (unsigned)seq, (unsigned long)t_us, twr_label(TWR_SET_GAINS_CONTROLLER_LABELS, 3u, m->controller), (double)m->k1, (double)m->k2, (double)m->rho, (double)m->delta, (double)m->delta1, (double)m->delta2, (double)m->delta3, (double)m->kp, (double)m->ki, (double)m->kd);
    if (n < 0 || (size_t)n >= cap) return -1;
    return twr_text_finish(out, cap, n);
}

static inline int twr_check_frame(const uint8_t *raw, size_t n)
{
    size_t size;
    uint8_t extra;
    if (n < 10 || raw[0] != TWR_PROTOCOL_VERSION) return -1;
    switch (raw[1]) {
    case TWR_ID_HELLO: size = TWR_SIZE_HELLO; extra = TWR_SCHEMA_HELLO; break;
    case TWR_ID_HEARTBEAT: size = TWR_SIZE_HEARTBEAT; extra = TWR_SCHEMA_HEARTBEAT; break;
    case TWR_ID_IMU_RAW: size = TWR_SIZE_IMU_RAW; extra = TWR_SCHEMA_IMU_RAW; break;
    case TWR_ID_ENCODERS: size = TWR_SIZE_ENCODERS; extra = TWR_SCHEMA_ENCODERS; break;
    case TWR_ID_MOTOR: size = TWR_SIZE_MOTOR; extra = TWR_SCHEMA_MOTOR; break;
    case TWR_ID_MOTOR_SAMPLE: size = TWR_SIZE_MOTOR_SAMPLE; extra = TWR_SCHEMA_MOTOR_SAMPLE; break;
    case TWR_ID_ATTITUDE: size = TWR_SIZE_ATTITUDE; extra = TWR_SCHEMA_ATTITUDE; break;
    case TWR_ID_TWMR_POSE: size = TWR_SIZE_TWMR_POSE; extra = TWR_SCHEMA_TWMR_POSE; break;
    case TWR_ID_TWIP_STATE: size = TWR_SIZE_TWIP_STATE; extra = TWR_SCHEMA_TWIP_STATE; break;
    case TWR_ID_SYSTEM: size = TWR_SIZE_SYSTEM; extra = TWR_SCHEMA_SYSTEM; break;
    case TWR_ID_DEVICE_STATS: size = TWR_SIZE_DEVICE_STATS; extra = TWR_SCHEMA_DEVICE_STATS; break;
    case TWR_ID_PONG: size = TWR_SIZE_PONG; extra = TWR_SCHEMA_PONG; break;
    case TWR_ID_ACK: size = TWR_SIZE_ACK; extra = TWR_SCHEMA_ACK; break;
    case TWR_ID_PING: size = TWR_SIZE_PING; extra = TWR_SCHEMA_PING; break;
    case TWR_ID_SET_MODE: size = TWR_SIZE_SET_MODE; extra = TWR_SCHEMA_SET_MODE; break;
    case TWR_ID_SET_DUTY: size = TWR_SIZE_SET_DUTY; extra = TWR_SCHEMA_SET_DUTY; break;
    case TWR_ID_SET_STREAM_RATE: size = TWR_SIZE_SET_STREAM_RATE; extra = TWR_SCHEMA_SET_STREAM_RATE; break;
    case TWR_ID_SET_CALIBRATION: size = TWR_SIZE_SET_CALIBRATION; extra = TWR_SCHEMA_SET_CALIBRATION; break;
    case TWR_ID_SET_GAINS: size = TWR_SIZE_SET_GAINS; extra = TWR_SCHEMA_SET_GAINS; break;
    default: return -1;
    }
    if (n != size) return -1;
    if (twr_crc16(twr_crc16(0xFFFF, raw, n - 2), &extra, 1) != twr_get_u16(raw + n - 2)) return -1;
    return raw[1];
}

#endif /* TWR_LINK_H */
