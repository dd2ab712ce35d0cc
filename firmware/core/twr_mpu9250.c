#include "twr_mpu9250.h"

#include "twr_link.h"

#define R_SMPLRT_DIV 0x19u
#define R_CONFIG 0x1Au
#define R_GYRO_CONFIG 0x1Bu
#define R_ACCEL_CONFIG 0x1Cu
#define R_ACCEL_CONFIG2 0x1Du
#define R_USER_CTRL 0x6Au
#define R_PWR_MGMT_2 0x6Cu
#define READ 0x80u

static int reg_write(const twr_board_t *b, uint8_t reg, uint8_t value)
{
    uint8_t buf[2] = {reg, value};
    return b->spi(b->ctx, TWR_MPU_REG_HZ, buf, sizeof buf);
}

static int reg_read(const twr_board_t *b, uint8_t reg, uint8_t *value)
{
    uint8_t buf[2] = {(uint8_t)(reg | READ), 0};
    if (!b->spi(b->ctx, TWR_MPU_REG_HZ, buf, sizeof buf)) return 0;
    *value = buf[1];
    return 1;
}

static unsigned fs_bits(unsigned value, unsigned lowest)
{
    unsigned bits = 0;
    while (bits < 3u && (lowest << bits) < value) bits++;
    return bits;
}

int twr_mpu_start(const twr_board_t *b, unsigned gyro_fs_dps, unsigned accel_fs_g, uint32_t *detail)
{
    uint8_t who = 0;
    *detail = 0;
    /* H_RESET: every register to its reset value, then the part's start-up time */
    if (!reg_write(b, TWR_MPU_PWR_MGMT_1, 0x80u)) return TWR_HELLO_FAULT_IMU_NO_ANSWER;
    b->delay_us(b->ctx, TWR_MPU_START_US);
    if (!reg_read(b, TWR_MPU_WHO_AM_I, &who)) return TWR_HELLO_FAULT_IMU_NO_ANSWER;
    if (who != 0x71u && who != 0x73u && who != 0x70u) {
        *detail = who;
        return TWR_HELLO_FAULT_IMU_NOT_FOUND;
    }
    const uint8_t config[][2] = {
        {R_USER_CTRL, 0x10u},      /* I2C_IF_DIS: SPI only */
        {TWR_MPU_PWR_MGMT_1, 0x01u},  /* CLKSEL 1: the gyro's PLL once it runs */
        {R_PWR_MGMT_2, 0x00u},     /* every axis on */
        {R_SMPLRT_DIV, 0x00u},
        {R_CONFIG, 0x00u},         /* DLPF_CFG 0: the gyro at 8 kHz, 250 Hz bandwidth */
        {R_GYRO_CONFIG, (uint8_t)(fs_bits(gyro_fs_dps, 250u) << 3)},  /* FCHOICE_B 00 */
        {R_ACCEL_CONFIG, (uint8_t)(fs_bits(accel_fs_g, 2u) << 3)},
        {R_ACCEL_CONFIG2, 0x01u},  /* A_DLPF_CFG 1: 1 kHz, 218 Hz bandwidth */
    };
    for (unsigned k = 0; k < sizeof config / sizeof config[0]; k++)
        if (!reg_write(b, config[k][0], config[k][1])) return TWR_HELLO_FAULT_IMU_NO_ANSWER;
    for (unsigned k = 0; k < sizeof config / sizeof config[0]; k++) {
        uint8_t got = 0;
        if (!reg_read(b, config[k][0], &got)) return TWR_HELLO_FAULT_IMU_NO_ANSWER;
        if (got != config[k][1]) {
            *detail = ((uint32_t)config[k][0] << 16) | ((uint32_t)config[k][1] << 8) | got;
            return TWR_HELLO_FAULT_IMU_CONFIG;
        }
    }
    return TWR_HELLO_FAULT_NONE;
}

static int burst(const twr_board_t *b, uint8_t reg, uint8_t *out, unsigned n)
{
    uint8_t buf[15] = {(uint8_t)(reg | READ)};
    if (!b->spi(b->ctx, TWR_MPU_SENSOR_HZ, buf, n + 1u)) return 0;
    for (unsigned k = 0; k < n; k++) out[k] = buf[k + 1u];
    return 1;
}

static void counts(const uint8_t *b, int16_t out[3])
{
    for (int k = 0; k < 3; k++) out[k] = (int16_t)(uint16_t)((b[2 * k] << 8) | b[2 * k + 1]);
}

int twr_mpu_gyro(const twr_board_t *b, int16_t gyro[3])
{
    uint8_t r[6];
    if (!burst(b, TWR_MPU_GYRO_XOUT_H, r, sizeof r)) return 0;
    counts(r, gyro);
    return 1;
}

int twr_mpu_accel(const twr_board_t *b, int16_t accel[3])
{
    uint8_t r[6];
    if (!burst(b, TWR_MPU_ACCEL_XOUT_H, r, sizeof r)) return 0;
    counts(r, accel);
    return 1;
}

int twr_mpu_read(const twr_board_t *b, int16_t gyro[3], int16_t accel[3])
{
    uint8_t r[14];  /* ACCEL_XOUT_H .. GYRO_ZOUT_L: the accelerometer, the temperature, the gyro */
    if (!burst(b, TWR_MPU_ACCEL_XOUT_H, r, sizeof r)) return 0;
    counts(r, accel);
    counts(r + 8, gyro);
    return 1;
}
