/* The board interface: what the core's main loop (twr_app.c) asks of a board.  Each
 * target fills one twr_board_t: the STM32F407's registers (stm32f407/board.c), the
 * Cortex-M3 image's, and the simulated board (firmware/sim/), whose peripherals take the
 * time they take on the chip.  ctx is the board's own state, handed back to every call. */
#ifndef TWR_BOARD_H
#define TWR_BOARD_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    void *ctx;
    uint32_t cpu_hz;                                   /* what cycles() counts */
    uint32_t (*micros)(void *ctx);                     /* since boot, wrapping */
    uint32_t (*cycles)(void *ctx);                     /* the CPU's cycle counter, wrapping */
    size_t (*uart_read)(void *ctx, uint8_t *out, size_t cap);  /* bytes received, at most cap */
    void (*uart_hold)(void *ctx);                      /* send nothing from the queue until kick */
    void (*uart_kick)(void *ctx);                      /* send what the device queued */
    int (*imu)(void *ctx, int16_t gyro[3], int16_t accel[3]);  /* the MPU9250: 1 when read */
    void (*encoders)(void *ctx, int32_t counts[2]);
    void (*currents)(void *ctx, uint16_t adc[2]);
    int32_t (*pwm_top)(void *ctx);
    void (*pwm)(void *ctx, int motor, int32_t counts);  /* signed: the sign is the direction */
    void (*idle)(void *ctx);                           /* nothing due: wait for an interrupt */
    /* NULL on a chip, whose cycle counter measures each task; the simulated board charges
     * a task's instructions (measured on the STM32 image) to its clock here */
    void (*spent)(void *ctx, int task);
} twr_board_t;

#endif
