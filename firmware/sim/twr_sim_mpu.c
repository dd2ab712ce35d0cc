#include "twr_sim_mpu.h"

#include <math.h>
#include <string.h>

/* ------------------------------------------------------------------ the generator:
 * xoshiro256+ seeded by splitmix64, normal deviates by Marsaglia's polar method */
static uint64_t splitmix(uint64_t *x)
{
    uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

void twr_sim_seed(twr_sim_rng_t *r, uint64_t seed)
{
    for (int k = 0; k < 4; k++) r->s[k] = splitmix(&seed);
    r->has_spare = 0;
}

static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

double twr_sim_uniform(twr_sim_rng_t *r)
{
    uint64_t *s = r->s, out = s[0] + s[3], t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return (double)(out >> 11) * 0x1.0p-53;
}

double twr_sim_gauss(twr_sim_rng_t *r)
{
    if (r->has_spare) {
        r->has_spare = 0;
        return r->spare;
    }
    double u, v, q;
    do {
        u = 2.0 * twr_sim_uniform(r) - 1.0;
        v = 2.0 * twr_sim_uniform(r) - 1.0;
        q = u * u + v * v;
    } while (q >= 1.0 || q == 0.0);
    double k = sqrt(-2.0 * log(q) / q);
    r->spare = v * k;
    r->has_spare = 1;
    return u * k;
}

/* ------------------------------------------------------------------ the part */
#define R_SMPLRT_DIV 0x19
#define R_CONFIG 0x1A
#define R_GYRO_CONFIG 0x1B
#define R_ACCEL_CONFIG 0x1C
#define R_ACCEL_CONFIG2 0x1D
#define R_ACCEL_XOUT_H 0x3B
#define R_PWR_MGMT_1 0x6B
#define R_WHO_AM_I 0x75

/* the gyro's noise bandwidth [Hz] by DLPF_CFG (the register map's table), the accelerometer's */
static const double GYRO_BW[8] = {250, 184, 92, 41, 20, 10, 5, 3600};
static const double ACCEL_BW[8] = {218.1, 218.1, 99, 44.8, 21.2, 10.2, 5.05, 420};

void twr_sim_mpu_reset(twr_sim_mpu_t *m, uint64_t t_ns)
{
    memset(m->reg, 0, sizeof m->reg);
    m->reg[R_PWR_MGMT_1] = 0x01;
    m->reg[R_WHO_AM_I] = TWR_MPU_WHO_AM_I_VALUE;
    m->next_sample_ns = 0;
    m->next_accel_ns = 0;
    m->ready_ns = t_ns + m->start_ns;
}

static void put(uint8_t *r, double counts)
{
    double c = counts > 32767.0 ? 32767.0 : counts < -32768.0 ? -32768.0 : counts;
    int16_t v = (int16_t)lrint(c);
    r[0] = (uint8_t)((uint16_t)v >> 8);
    r[1] = (uint8_t)v;
}

/* the gyro's output period [ns]: 1 kHz through the DLPF (over 1 + SMPLRT_DIV), 8 kHz
 * without it, 32 kHz with FCHOICE_B */
static uint64_t gyro_period_ns(const twr_sim_mpu_t *m)
{
    unsigned dlpf = m->reg[R_CONFIG] & 7u;
    if (m->reg[R_GYRO_CONFIG] & 3u) return 31250u;
    if (dlpf == 0 || dlpf == 7) return 125000u;
    return 1000000ull * (1u + m->reg[R_SMPLRT_DIV]);
}

static uint64_t accel_period_ns(const twr_sim_mpu_t *m)
{
    return (m->reg[R_ACCEL_CONFIG2] & 8u) ? 250000u : 1000000u;  /* 4 kHz with ACCEL_FCHOICE_B */
}

static uint64_t next_after(uint64_t t_ns, uint64_t period)
{
    return (t_ns / period + 1u) * period;
}

static void sample(twr_sim_mpu_t *m, twr_sim_rng_t *rng, uint64_t t_ns, const double omega[3],
                   const double force[3])
{
    if (t_ns >= m->next_sample_ns) {
        uint64_t period = gyro_period_ns(m);
        double fs = 250.0 * (double)(1u << ((m->reg[R_GYRO_CONFIG] >> 3) & 3u));
        double k = m->model_gyro_fs_dps / fs, bw = (m->reg[R_GYRO_CONFIG] & 3u) ? 8800.0 : GYRO_BW[m->reg[R_CONFIG] & 7u];
        /* the bias's random walk, a step a millisecond (the 8 kHz samples share it) */
        double dt = m->reads ? (double)(t_ns - m->last_gyro_ns) * 1e-9 : 0.0;
        int walk = dt >= 1e-3 || !m->reads;
        /* white noise of the datasheet's density over the bandwidth, through the DLPF's
         * first-order pole at it: samples taken faster than the filter passes (8 kHz at
         * 250 Hz) carry much of the same noise, as a real part's do */
        if (period != m->lp_period_ns || bw != m->lp_bw) {  /* the coefficients, once a setting */
            double a = exp(-6.283185307179586 * bw * (double)period * 1e-9);
            m->lp_a = a;
            m->lp_b = sqrt(1.0 - a * a) * m->noise_density_g * sqrt(bw);
            m->lp_period_ns = period;
            m->lp_bw = bw;
        }
        for (int i = 0; i < 3; i++) {
            if (walk) m->drift_g[i] += m->walk_g * sqrt(dt) * twr_sim_gauss(rng);
            m->lp_g[i] = m->lp_a * m->lp_g[i] + m->lp_b * twr_sim_gauss(rng);
            double y = m->inv_g[3 * i] * omega[0] + m->inv_g[3 * i + 1] * omega[1] + m->inv_g[3 * i + 2] * omega[2];
            y += m->bias_g[i] + m->drift_g[i] + m->lp_g[i];
            put(&m->reg[0x43 + 2 * i], y * k);
        }
        if (walk) m->last_gyro_ns = t_ns;
        m->next_sample_ns = next_after(t_ns, period);
    }
    if (t_ns >= m->next_accel_ns) {
        double fs = 2.0 * (double)(1u << ((m->reg[R_ACCEL_CONFIG] >> 3) & 3u));
        double k = m->model_accel_fs_g / fs, bw = (m->reg[R_ACCEL_CONFIG2] & 8u) ? 1130.0 : ACCEL_BW[m->reg[R_ACCEL_CONFIG2] & 7u];
        for (int i = 0; i < 3; i++) {
            double y = m->inv_a[3 * i] * force[0] + m->inv_a[3 * i + 1] * force[1] + m->inv_a[3 * i + 2] * force[2];
            y += m->bias_a[i] + m->noise_density_a * sqrt(bw) * twr_sim_gauss(rng);
            put(&m->reg[R_ACCEL_XOUT_H + 2 * i], y * k);
        }
        m->next_accel_ns = next_after(t_ns, accel_period_ns(m));
    }
    m->reads++;
}

int twr_sim_mpu_sampling(const twr_sim_mpu_t *m, uint64_t t_ns)
{
    return t_ns >= m->next_sample_ns || t_ns >= m->next_accel_ns;
}

/* the registers the part reads out at up to 20 MHz (INT_STATUS, the sensors' outputs) */
static int sensor_register(unsigned a) { return a >= 0x3Au && a <= 0x48u; }

void twr_sim_mpu_spi(twr_sim_mpu_t *m, twr_sim_rng_t *rng, uint64_t t_ns, uint32_t hz, uint8_t *buf, uint32_t n,
                     const double omega[3], const double force[3], int fault)
{
    if (n < 1) return;
    uint8_t addr = buf[0] & 0x7Fu, *data = buf + 1;
    uint32_t len = n - 1u;
    int read = (buf[0] & 0x80u) != 0, up = t_ns >= m->ready_ns;
    int sensors_only = read && sensor_register(addr) && sensor_register(addr + (len ? len - 1u : 0u));
    /* over its speed: 1 MHz for any register, 20 MHz for the sensors' (10 % of margin) */
    int too_fast = hz > (sensors_only ? 22000000u : 1100000u);
    buf[0] = 0;
    if (!read) {
        if (!up || too_fast || fault == TWR_SIM_FAULT_IMU) return;
        for (uint32_t k = 0; k < len && addr + k < sizeof m->reg; k++) {
            uint8_t a = (uint8_t)(addr + k);
            if (a == R_PWR_MGMT_1 && (data[k] & 0x80u)) {  /* H_RESET: the registers' reset values, the start-up */
                twr_sim_mpu_reset(m, t_ns);
                continue;
            }
            if (fault == TWR_SIM_FAULT_IMU_WRITES && a != R_PWR_MGMT_1) continue;
            if (a != R_WHO_AM_I) m->reg[a] = data[k];
        }
        return;
    }
    int dead = !up || too_fast || fault == TWR_SIM_FAULT_IMU || fault == TWR_SIM_FAULT_IMU_ZEROS;
    if (!dead && fault != TWR_SIM_FAULT_IMU_STUCK && addr <= 0x48 && addr + len > R_ACCEL_XOUT_H)
        sample(m, rng, t_ns, omega, force);
    for (uint32_t k = 0; k < len; k++) {
        unsigned a = addr + k;
        data[k] = dead ? 0 : (a == R_WHO_AM_I && fault == TWR_SIM_FAULT_IMU_ID) ? TWR_SIM_WRONG_ID
                         : (a < sizeof m->reg ? m->reg[a] : 0);
    }
}
