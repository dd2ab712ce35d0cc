/* The MPU9250 on SPI (PS-MPU-9250A-01 rev 1.1, RM-MPU-9250A-00 rev 1.6), the same on every
 * board over its spi primitive (twr_board.h).  Start: a device reset, the part's start-up
 * time, WHO_AM_I (the MPU9250's 0x71, the MPU9255's 0x73, the MPU6500's 0x70), the I2C
 * interface off, the PLL clock, the full scales and filters written and each read back.  The
 * gyro runs at its highest filtered output rate (DLPF_CFG 0: 8 kHz, 250 Hz bandwidth) for
 * the 125 us task, which reads its six bytes only; the accelerometer (1 kHz, 218 Hz) is read
 * in the 1 ms task.  Register access runs at up to 1 MHz, the sensor reads at up to 20 MHz
 * (the datasheet's two limits). */
#ifndef TWR_MPU9250_H
#define TWR_MPU9250_H

#include <stdint.h>

#include "twr_board.h"

#define TWR_MPU_REG_HZ 1000000u       /* every register, read and write */
#define TWR_MPU_SENSOR_HZ 20000000u   /* the sensor registers, read only */
#define TWR_MPU_START_US 100000u      /* start-up time for register access: 100 ms at most */

#define TWR_MPU_WHO_AM_I 0x75u
#define TWR_MPU_PWR_MGMT_1 0x6Bu
#define TWR_MPU_ACCEL_XOUT_H 0x3Bu
#define TWR_MPU_GYRO_XOUT_H 0x43u

/* reset and configure the part for gyro_fs_dps (250 .. 2000) and accel_fs_g (2 .. 16):
 * 0, or the fault (TWR_HELLO_FAULT_IMU_*) with its detail (twr.link.faults) */
int twr_mpu_start(const twr_board_t *b, unsigned gyro_fs_dps, unsigned accel_fs_g, uint32_t *detail);
/* the gyro's counts (six bytes); the accelerometer's; both (one 14-byte burst): 1 when read */
int twr_mpu_gyro(const twr_board_t *b, int16_t gyro[3]);
int twr_mpu_accel(const twr_board_t *b, int16_t accel[3]);
int twr_mpu_read(const twr_board_t *b, int16_t gyro[3], int16_t accel[3]);

#endif
