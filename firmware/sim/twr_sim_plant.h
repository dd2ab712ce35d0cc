/* The simulated board's physics (twr_sim_plant.c). */
#ifndef TWR_SIM_PLANT_H
#define TWR_SIM_PLANT_H

#include "twr_sim.h"

#define TWR_SIM_GROUND_RAD 1.35  /* the body's edge touches the floor (about 77 deg) */

double twr_sim_friction(const twr_sim_motor_params_t *p, double w);
/* one motor over dt at the PWM duty (-1..1) against the load [N m] */
void twr_sim_motor_step(twr_sim_motor_t *m, double duty, double dt, double load);
int32_t twr_sim_motor_count(const twr_sim_motor_t *m, int32_t counts_per_rev);
/* (6.1) over dt under the two motors at their duties (semi-implicit Euler) */
void twr_sim_twip_step(twr_sim_twip_t *p, twr_sim_motor_t m[2], const double duty[2], double dt);
/* (6.1) over dt under the wheels' total torque u [N m] as given (perfect actuators); the
 * encoders' shafts follow */
void twr_sim_twip_step_torque(twr_sim_twip_t *p, twr_sim_motor_t m[2], double u, double dt);
/* the body rate [rad/s] and the specific force [m/s^2] at the IMU */
void twr_sim_twip_imu(const twr_sim_twip_t *p, double omega[3], double force[3]);
/* (4.4) on the two motors; disturbed: with Phi and Psi of (4.5) */
void twr_sim_twmr_step(twr_sim_twmr_t *p, twr_sim_motor_t m[2], const double duty[2], double dt, int disturbed);

#endif
