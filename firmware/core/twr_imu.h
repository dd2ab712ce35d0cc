/* The IMU's error model as the firmware applies it to raw counts (thesis Appendix C.2.1,
 * imu_tk's convention): calibrated = T K (raw - b), T the misalignment (3 angles for the
 * accelerometer, upper triangular; 6 for the gyroscope), K the scale [SI/count], b the
 * bias [count] -- the fields of set_calibration. */
#ifndef TWR_IMU_H
#define TWR_IMU_H

typedef struct {
    float tk[9];   /* T K, row-major */
    float bias[3]; /* [count] */
} twr_triad_t;

/* n_angles 3 (yz, zy, zx: the accelerometer) or 6 (yz, zy, xz, zx, xy, yx: the gyroscope) */
void twr_triad_set(twr_triad_t *t, const float scale[3], const float *misalignment, int n_angles,
                   const float bias[3]);
/* out = T K (raw - b) */
void twr_triad_apply(const twr_triad_t *t, const float raw[3], float out[3]);
/* out = T K raw: for a gyroscope whose zero-rate output was taken off already */
void twr_triad_scale(const twr_triad_t *t, const float raw[3], float out[3]);

#endif
