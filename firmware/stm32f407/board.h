/* The STM32F407 board's side of the firmware: what main.c calls. */
#ifndef TWR_STM32_BOARD_H
#define TWR_STM32_BOARD_H

#include <stddef.h>
#include <stdint.h>

#define BOARD_TICK_US 125u    /* SysTick: the gyro task's period (Section 5.4) */
#define BOARD_PWM_HZ 20000u   /* the H-bridges' PWM */
#define BOARD_BAUD 115200u    /* the Bluetooth module's UART */

extern uint32_t board_clock_hz;
extern int board_emulated;  /* running in QEMU's STM32F4, which models no RCC */

typedef int (*board_tx_source_t)(uint8_t *byte);  /* the next byte to send: 1, or 0 when none */

void board_init(uint32_t baud, unsigned gyro_fs_dps);
uint32_t board_ticks(void);
uint32_t board_micros(void);
uint32_t board_cycles(void);
uint32_t board_serial(void);  /* from the chip's unique id (0 in the emulator) */
size_t board_uart_read(uint8_t *out, size_t cap);
void board_uart_kick(board_tx_source_t source);  /* send from source, by interrupt */
void board_uart_hold(void);                       /* until the next kick, send nothing */
/* USART2, the processor-in-the-loop image's link to the PC's plant: interrupt RX, blocking TX */
void board_pil_init(uint32_t baud);
size_t board_pil_read(uint8_t *out, size_t cap);
void board_pil_write(const uint8_t *data, size_t n);
int32_t board_pwm_top(void);
void board_pwm(int motor, int32_t counts);
void board_encoders(int32_t counts[2]);
int board_imu(int16_t gyro[3], int16_t accel[3]);
void board_currents(uint16_t adc[2]);

#endif
