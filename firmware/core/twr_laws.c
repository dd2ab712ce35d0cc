/* The robots' control laws: see twr_laws.h. */
#include "twr_laws.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#define FRICTION_SPEED_RAD_S 0.1f   /* below: the firmware deems a motor at rest */
#define FRICTION_TORQUE_MIN 0.005f  /* [N m] per motor: smaller requests at rest get no push */

static float clampf(float v, float lo, float hi) { return v < lo ? lo : (v > hi ? hi : v); }

/* ------------------------------------------------------------ the motor */
float twr_friction_torque(const twr_motor_params_t *m, float omega)
{
    if (omega == 0.0f)
        return 0.0f;
    return m->B_M * omega + copysignf(m->T_c + m->C_M * omega * omega, omega);
}

float twr_torque_to_duty(float u_total, float rel_speed, const twr_motor_params_t *m, int compensate_friction)
{
    float tau = 0.5f * u_total;
    if (compensate_friction) {
        if (fabsf(rel_speed) > FRICTION_SPEED_RAD_S)
            tau += copysignf(m->T_c, rel_speed);
        else if (fabsf(tau) > FRICTION_TORQUE_MIN)
            tau += copysignf(m->T_c, tau);
    }
    float v = m->R * tau / m->K_T + m->K_E * rel_speed;
    return clampf(v / m->supply_v, -1.0f, 1.0f);
}

/* ------------------------------------------------------------ the pendulum */
float twr_twip_smc(const twr_twip_smc_t *g, const float x[4], float *sigma)
{
    const float n1 = g->n[0], n2 = g->n[1], n3 = g->n[2], n4 = g->n[3];
    const float det = n1 * n4 - n2 * n2;
    const float c = (n1 + n2) / (n2 + n4);
    const float b2 = -(n2 + n4) / det;
    const float w1 = x[0], w2 = x[1] + c * x[3], w3 = x[2], w4 = x[3]; /* omega = T_r e (5.12) */
    const float s = g->delta1 * w1 + g->delta2 * w2 + g->delta3 * w3 + w4;
    const float s3 = sinf(x[3]), s1 = sinf(x[1]);
    const float beta = fabsf(x[3]) / 40.0f + 7.0f / 200.0f * s3 * s3;                    /* (5.35) */
    const float gamma = 217.6284f * (11.0f / 200.0f * fabsf(x[1]) + 6.0f / 125.0f * s1 * s1) + 5.0f;
    const float gain = fabsf(b2) * beta + (fabsf(g->delta2) + 1.0f) * gamma + g->rho;
    const float inner = g->delta1 * w2 + (n3 * n4 / det + n3 / (n2 + n4) * g->delta2) * w3
                        + (g->delta3 - c * g->delta1) * w4 + gain * s / (fabsf(s) + g->eps);
    if (sigma)
        *sigma = s;
    return -inner / b2;
}

void twr_slope_bounds(const float y[3], float *zeta, float *xi)
{
    const float s = sinf(y[2]);
    const float norm = sqrtf(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]);
    *zeta = 0.25f * fabsf(s) + 0.4f * norm;
    *xi = 0.005f * s * s + 0.001f * s * s * fabsf(y[0]);
}

/* a in place to its inverse (n x n, row-major, n <= 4) by Gauss-Jordan with partial
 * pivoting; -1 when singular */
static int invert(float *a, int n)
{
    float inv[16];
    for (int i = 0; i < n * n; i++)
        inv[i] = (i / n == i % n) ? 1.0f : 0.0f;
    for (int col = 0; col < n; col++) {
        int piv = col;
        for (int r = col + 1; r < n; r++)
            if (fabsf(a[r * n + col]) > fabsf(a[piv * n + col]))
                piv = r;
        if (fabsf(a[piv * n + col]) < 1e-12f)
            return -1;
        for (int k = 0; k < n; k++) {
            float t = a[col * n + k]; a[col * n + k] = a[piv * n + k]; a[piv * n + k] = t;
            t = inv[col * n + k]; inv[col * n + k] = inv[piv * n + k]; inv[piv * n + k] = t;
        }
        const float d = a[col * n + col];
        for (int k = 0; k < n; k++) {
            a[col * n + k] /= d;
            inv[col * n + k] /= d;
        }
        for (int r = 0; r < n; r++) {
            if (r == col)
                continue;
            const float f = a[r * n + col];
            for (int k = 0; k < n; k++) {
                a[r * n + k] -= f * a[col * n + k];
                inv[r * n + k] -= f * inv[col * n + k];
            }
        }
    }
    for (int i = 0; i < n * n; i++)
        a[i] = inv[i];
    return 0;
}

int twr_twip_sofc_init(twr_twip_sofc_t *g, const float A[16], const float B[4], const float E[4],
                       float K1, float K2, float L_zeta, float L_xi, float delta, float rho,
                       float eps, float x2d)
{
    /* T of (6.12): its first row annihilates B, its last is [K1, K2, 0, 1] */
    float t_inv[16] = {0, 0, -1, B[2] / B[3], 1, 0, 0, 0, 0, 1, 0, 0, K1, K2, 0, 1};
    if (invert(t_inv, 4))
        return -1;
    /* C2 = (C T^-1)[:, 1:] with C selecting x1, x2 and x4 (6.6) */
    static const int rows_of_c[3] = {0, 1, 3};
    float c2[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            c2[i * 3 + j] = t_inv[rows_of_c[i] * 4 + j + 1];
    if (invert(c2, 3))
        return -1;
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 3; j++) {
            float acc = 0.0f;
            for (int k = 0; k < 3; k++)
                acc += t_inv[i * 4 + k + 1] * c2[k * 3 + j];
            g->reconstruct[i][j] = acc;
        }
    g->gamma[0] = K1;
    g->gamma[1] = K2;
    g->gamma[2] = 1.0f;
    g->gcb = K1 * B[0] + K2 * B[1] + B[3];
    g->gce = K1 * E[0] + K2 * E[1] + E[3];
    float norm2 = 0.0f;
    for (int j = 0; j < 4; j++) {
        g->gca[j] = K1 * A[0 * 4 + j] + K2 * A[1 * 4 + j] + A[3 * 4 + j];
        norm2 += g->gca[j] * g->gca[j];
    }
    g->constant_gain = (fabsf(g->gcb) * L_zeta + fabsf(g->gce) * L_xi + sqrtf(norm2)) * delta + rho;
    g->x2d = x2d;
    g->eps = eps;
    memcpy(g->A, A, sizeof g->A);
    memcpy(g->B, B, sizeof g->B);
    memcpy(g->E, E, sizeof g->E);
    g->L_zeta = L_zeta;
    g->L_xi = L_xi;
    return 0;
}

static int positive(float v) { return v > 0.0f && v < 3.4e38f; }

int twr_twip_sofc_set(twr_twip_sofc_t *g, float K1, float K2, float switching_gain, float eps)
{
    twr_twip_sofc_t next;
    if (!positive(K1) || !positive(K2) || !positive(switching_gain) || !positive(eps))
        return -1;
    /* delta 0, rho the gain: (6.49)'s constant term is the design's, computed on the PC */
    if (twr_twip_sofc_init(&next, g->A, g->B, g->E, K1, K2, g->L_zeta, g->L_xi, 0.0f, switching_gain,
                           eps, g->x2d))
        return -1;
    *g = next;
    return 0;
}

float twr_twip_sofc(const twr_twip_sofc_t *g, const float y[3], float *sigma)
{
    float x_hat[4];
    for (int i = 0; i < 4; i++)
        x_hat[i] = g->reconstruct[i][0] * y[0] + g->reconstruct[i][1] * y[1] + g->reconstruct[i][2] * y[2];
    const float s = g->gamma[0] * y[0] + g->gamma[1] * (y[1] - g->x2d) + g->gamma[2] * y[2]; /* (6.31) */
    float zeta, xi;
    twr_slope_bounds(y, &zeta, &xi);
    const float gain = fabsf(g->gcb) * zeta + fabsf(g->gce) * xi + g->constant_gain;
    float inner = gain * s / (fabsf(s) + g->eps);
    for (int j = 0; j < 4; j++)
        inner += g->gca[j] * x_hat[j];
    if (sigma)
        *sigma = s;
    return -inner / g->gcb;
}

/* ------------------------------------------------------------ the twmr */
void twr_tracking_error(const float q[3], const float q_d[3], float qe[3])
{
    const float c = cosf(q[2]), s = sinf(q[2]);
    const float dx = q_d[0] - q[0], dy = q_d[1] - q[1];
    qe[0] = c * dx + s * dy;
    qe[1] = -s * dx + c * dy;
    qe[2] = atan2f(sinf(q_d[2] - q[2]), cosf(q_d[2] - q[2]));
}

void twr_uncertainty_bounds(const float qe[3], float v_d, float w_d, float *varpi, float *gamma)
{
    const float s = sinf(qe[2]);
    *varpi = 0.8f * sqrtf(qe[0] * qe[0] + qe[1] * qe[1] + qe[2] * qe[2]) + 0.5f * fabsf(v_d * w_d);
    *gamma = 0.1f * s * s;
}

/* the spectral norm of a 2 x n matrix (n <= 3, row-major): sqrt of M M^T's larger eigenvalue */
static float norm2x(const float *m, int n)
{
    float a = 0.0f, b = 0.0f, c = 0.0f;
    for (int k = 0; k < n; k++) {
        a += m[k] * m[k];
        b += m[k] * m[n + k];
        c += m[n + k] * m[n + k];
    }
    const float h = 0.5f * (a - c);
    return sqrtf(0.5f * (a + c) + sqrtf(h * h + b * b));
}

void twr_twmr_smc(const twr_twmr_smc_t *g, const float q[3], const float q_d[3], float v_d, float w_d,
                  float u[2], float qe_out[3], float sigma_out[2])
{
    float qe[3];
    twr_tracking_error(q, q_d, qe);
    const float xe = qe[0], ye = qe[1], th_e = qe[2];
    const float k = g->K2 / (1.0f + ye * ye);
    const float sigma[2] = {xe, g->K1 * th_e + g->K2 * atanf(ye)};                  /* (4.31) */
    const float lam[4] = {-1.0f, ye, 0.0f, -(g->K1 + k * xe)};                        /* (4.43) */
    const float a = q_d[2] - th_e;
    const float xi[6] = {-cosf(a), -sinf(a), 0.0f, k * sinf(a), -k * cosf(a), -g->K1}; /* (4.44) */
    float varpi, gamma;
    twr_uncertainty_bounds(qe, v_d, w_d, &varpi, &gamma);
    const float gain = norm2x(lam, 2) * varpi + norm2x(xi, 3) * gamma + g->rho;
    const float sn = sqrtf(sigma[0] * sigma[0] + sigma[1] * sigma[1]) + g->delta;
    /* drift = Gamma_m [v_d cos th_e, v_d sin th_e, w_d] with Gamma_m of (4.42) */
    const float r0 = v_d * cosf(th_e) + gain * sigma[0] / sn;
    const float r1 = k * v_d * sinf(th_e) + g->K1 * w_d + gain * sigma[1] / sn;
    /* u = -lam^-1 r, lam upper triangular */
    const float v1 = r1 / lam[3];
    const float v0 = (r0 - lam[1] * v1) / lam[0];
    u[0] = -v0;
    u[1] = -v1;
    if (qe_out)
        for (int i = 0; i < 3; i++)
            qe_out[i] = qe[i];
    if (sigma_out) {
        sigma_out[0] = sigma[0];
        sigma_out[1] = sigma[1];
    }
}

void twr_twmr_pid(const twr_twmr_pid_t *g, const float q[3], const float q_d[3], float v_d, float w_d,
                  float dt, float integral[3], float u[2], float qe_out[3])
{
    float qe[3], e[3];
    twr_tracking_error(q, q_d, qe);
    for (int i = 0; i < 3; i++) {
        integral[i] = clampf(integral[i] + qe[i] * dt, -1.0f, 1.0f); /* anti-windup */
        e[i] = qe[i] + g->ki * integral[i];                          /* PI: integral time 1/ki */
    }
    u[0] = v_d * cosf(qe[2]) + g->kx * e[0];
    u[1] = w_d + v_d * g->ky * e[1] + g->kth * e[2];
    if (qe_out)
        for (int i = 0; i < 3; i++)
            qe_out[i] = qe[i];
}

float twr_wheel_pid(const twr_wheel_pid_t *g, const twr_motor_params_t *m, float ref, float omega,
                    const float *prev_omega, float *integral, float dt)
{
    const float err = ref - omega;
    *integral = clampf(*integral + err * dt, -50.0f, 50.0f); /* anti-windup */
    /* derivative on the measurement: a step in the reference gives no kick */
    const float deriv = prev_omega ? -(omega - *prev_omega) / dt : 0.0f;
    const float pid = (g->kp * err + g->ki * *integral + g->kd * deriv) / g->pwm_full;
    const float ff = (m->K_E * ref + m->R / m->K_T * twr_friction_torque(m, ref)) / m->supply_v;
    return clampf(ff + pid, -1.0f, 1.0f);
}
