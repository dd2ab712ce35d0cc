/* The IMU's error model: see twr_imu.h. */
#include "twr_imu.h"

void twr_triad_set(twr_triad_t *t, const float scale[3], const float *m, int n_angles, const float bias[3])
{
    float T[9] = {1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 0.0f, 1.0f};
    /* imu_tk: accelerometer [[1, -yz, zy], [0, 1, -zx], [0, 0, 1]];
     * gyroscope [[1, -yz, zy], [xz, 1, -zx], [-xy, yx, 1]] */
    T[1] = -m[0];
    T[2] = m[1];
    if (n_angles == 6) {
        T[3] = m[2];
        T[5] = -m[3];
        T[6] = -m[4];
        T[7] = m[5];
    } else {
        T[5] = -m[2];
    }
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++)
            t->tk[i * 3 + j] = T[i * 3 + j] * scale[j];
        t->bias[i] = bias[i];
    }
}

void twr_triad_scale(const twr_triad_t *t, const float raw[3], float out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = t->tk[i * 3] * raw[0] + t->tk[i * 3 + 1] * raw[1] + t->tk[i * 3 + 2] * raw[2];
}

void twr_triad_apply(const twr_triad_t *t, const float raw[3], float out[3])
{
    const float d[3] = {raw[0] - t->bias[0], raw[1] - t->bias[1], raw[2] - t->bias[2]};
    twr_triad_scale(t, d, out);
}
