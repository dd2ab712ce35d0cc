/* The MPU9250 on the simulated SPI bus (PS-MPU-9250A-01, RM-MPU-9250A-00): a register file
 * with the part's reset values, written and read over the bus; its output registers take a
 * new sample at the output data rate its CONFIG, GYRO_CONFIG and ACCEL_CONFIG(2) select,
 * at the full scales they select, through the error model. */
#ifndef TWR_SIM_MPU_H
#define TWR_SIM_MPU_H

#include <stdint.h>

#include "twr_sim.h"

#define TWR_MPU_WHO_AM_I_VALUE 0x71

/* the part at power-up (the model's numbers stay) */
void twr_sim_mpu_reset(twr_sim_mpu_t *m);
/* one transaction at t_ns: the first byte the register (bit 7: read), then n data bytes;
 * omega [rad/s] and force [m/s^2] are the truth at the sensor now; dead: every bit reads 0 */
void twr_sim_mpu_transfer(twr_sim_mpu_t *m, twr_sim_rng_t *rng, uint64_t t_ns, uint8_t reg, uint8_t *data,
                          uint32_t n, const double omega[3], const double force[3], int dead);

/* whether a read of the output registers at t_ns takes a new sample (and needs the truth) */
int twr_sim_mpu_sampling(const twr_sim_mpu_t *m, uint64_t t_ns);

double twr_sim_gauss(twr_sim_rng_t *r);
double twr_sim_uniform(twr_sim_rng_t *r);
void twr_sim_seed(twr_sim_rng_t *r, uint64_t seed);

#endif
