/* The MPU9250 on the simulated SPI bus (PS-MPU-9250A-01, RM-MPU-9250A-00): a register file
 * with the part's reset values, written and read over the bus; its output registers take a
 * new sample at the output data rate its CONFIG, GYRO_CONFIG and ACCEL_CONFIG(2) select,
 * at the full scales they select, through the error model. */
#ifndef TWR_SIM_MPU_H
#define TWR_SIM_MPU_H

#include <stdint.h>

#include "twr_sim.h"

#define TWR_MPU_WHO_AM_I_VALUE 0x71
#define TWR_SIM_MPU_START_NS 11000000  /* its start-up time for register access (typical; 100 ms at most) */

/* the part at power-up or reset at t_ns: its registers' reset values; it answers from its
 * start-up time on (the model's numbers stay) */
void twr_sim_mpu_reset(twr_sim_mpu_t *m, uint64_t t_ns);
/* one SPI transaction at t_ns, its clock hz: buf[0] the register (bit 7: read), then n - 1
 * data bytes, read into buf.  The part takes none before its start-up time nor over its
 * speed (1 MHz for any register, 20 MHz for reading the sensors', each with 10 % of margin):
 * a write is lost, a read gives zeros.  omega [rad/s] and force [m/s^2] are the truth at
 * the sensor now; fault: the board's TWR_SIM_FAULT_* that touches the part now (or 0) */
void twr_sim_mpu_spi(twr_sim_mpu_t *m, twr_sim_rng_t *rng, uint64_t t_ns, uint32_t hz, uint8_t *buf, uint32_t n,
                     const double omega[3], const double force[3], int fault);

/* whether a read of the output registers at t_ns takes a new sample (and needs the truth) */
int twr_sim_mpu_sampling(const twr_sim_mpu_t *m, uint64_t t_ns);

double twr_sim_gauss(twr_sim_rng_t *r);
double twr_sim_uniform(twr_sim_rng_t *r);
void twr_sim_seed(twr_sim_rng_t *r, uint64_t seed);

#endif
