/* The robots' control laws (thesis Chapters 4-6), C99, single precision, no heap.
 *
 * Each law is a function of (state, gains): what a controller integrates between calls
 * (a PID's integral, the last measurement) is passed in and handed back, so the boards'
 * firmware, the virtual robots (through the Python binding) and `twr design` call the
 * same code.  Torques are the two wheels' total [N m]; motor constants refer to the
 * output shaft of the 30:1 gearbox.
 */
#ifndef TWR_LAWS_H
#define TWR_LAWS_H

/* ------------------------------------------------------------ the motor */
typedef struct {
    float K_T;      /* torque constant [N m/A] */
    float K_E;      /* back-EMF constant [V s/rad] */
    float R;        /* armature resistance [ohm] */
    float B_M;      /* viscous friction [N m s/rad] */
    float T_c;      /* Coulomb friction [N m] */
    float C_M;      /* quadratic friction [N m s^2/rad^2] */
    float supply_v; /* H-bridge supply [V] */
} twr_motor_params_t;

/* (C.12): viscous, Coulomb and quadratic friction torque at speed omega [N m] */
float twr_friction_torque(const twr_motor_params_t *m, float omega);

/* The firmware's inversion of (C.1), (C.5) at steady current: the duty (-1..1) that gives
 * half of u_total on a motor turning at rel_speed [rad/s]; with compensate_friction each
 * motor also supplies its Coulomb torque in the direction it turns (or is asked to). */
float twr_torque_to_duty(float u_total, float rel_speed, const twr_motor_params_t *m, int compensate_friction);

/* ------------------------------------------------------------ the pendulum */
/* State-feedback SMC (5.18), (5.29) for x_d = 0 with the bounds (5.35) and a boundary
 * layer eps; n1..n4 of (5.2). */
typedef struct {
    float n[4];
    float delta1, delta2, delta3, rho, eps;
} twr_twip_smc_t;

/* u [N m] for x = [Psi_W, dPsi_W, theta_p, dtheta_p]; *sigma the switching function */
float twr_twip_smc(const twr_twip_smc_t *g, const float x[4], float *sigma);

/* Static output feedback SMC (6.49) of Chapter 6 on y = [Psi_W, theta_p, dtheta_p] */
typedef struct {
    float A[16], B[4], E[4]; /* the linear model (6.53) the constants below come from */
    float L_zeta, L_xi;      /* the bounds' Lipschitz constants (6.49) */
    float x2d, eps;
    float reconstruct[4][3]; /* Theta2 C2^-1 of (6.48) */
    float gamma[3];          /* [K1, K2, 1] */
    float gca[4];            /* Gamma C A */
    float gcb, gce;          /* Gamma C B, Gamma C E */
    float constant_gain;
} twr_twip_sofc_t;

/* The law's constants from the linear model (6.53) (A row-major 4x4, B, E) and the
 * design's K1, K2, bounds' Lipschitz constants, delta, rho; 0 on success, -1 when the
 * model makes T or C2 singular. */
int twr_twip_sofc_init(twr_twip_sofc_t *g, const float A[16], const float B[4], const float E[4],
                       float K1, float K2, float L_zeta, float L_xi, float delta, float rho,
                       float eps, float x2d);
/* A design's K1, K2, constant switching gain and boundary layer (set_gains' twip_sofc) on
 * the law's own model: 0, or -1 (the law unchanged) when they are not finite and positive. */
int twr_twip_sofc_set(twr_twip_sofc_t *g, float K1, float K2, float switching_gain, float eps);
float twr_twip_sofc(const twr_twip_sofc_t *g, const float y[3], float *sigma);

/* zeta1 + zeta2 of (6.54) and xi1 + xi2 of (6.55) at the outputs y */
void twr_slope_bounds(const float y[3], float *zeta, float *xi);

/* ------------------------------------------------------------ the twmr */
/* q_e = [x_e, y_e, theta_e] of (4.22): the reference posture in the robot's frame */
void twr_tracking_error(const float q[3], const float q_d[3], float qe[3]);

/* varpi of (4.55) and gamma of (4.56) */
void twr_uncertainty_bounds(const float qe[3], float v_d, float w_d, float *varpi, float *gamma);

typedef struct { float K1, K2, rho, delta; } twr_twmr_smc_t;

/* Tracking SMC (4.41): u = [v, omega]; qe and sigma (each may be NULL) returned too */
void twr_twmr_smc(const twr_twmr_smc_t *g, const float q[3], const float q_d[3], float v_d, float w_d,
                  float u[2], float qe[3], float sigma[2]);

/* The PID baseline (Kanayama-structured PI on each posture error) */
typedef struct { float kx, ky, kth, ki; } twr_twmr_pid_t;
void twr_twmr_pid(const twr_twmr_pid_t *g, const float q[3], const float q_d[3], float v_d, float w_d,
                  float dt, float integral[3], float u[2], float qe[3]);

/* Wheel-speed PID (Table 4.1) on the motor model's feed-forward: the duty; *integral is
 * the error's integral (in/out); prev_omega the last measurement, or NULL on the first. */
typedef struct { float kp, ki, kd, pwm_full; } twr_wheel_pid_t;
float twr_wheel_pid(const twr_wheel_pid_t *g, const twr_motor_params_t *m, float ref, float omega,
                    const float *prev_omega, float *integral, float dt);

#endif
