/* The core's board interface (twr_board.h) over this board layer (board.h), shared by the
 * images' mains; the SIH image replaces the sensors and actuators with the simulated board's. */
#include "board_app.h"

#include "board.h"
#include "uart_link.h"

static uint32_t b_micros(void *ctx) { (void)ctx; return board_micros(); }
static uint32_t b_cycles(void *ctx) { (void)ctx; return board_cycles(); }
static size_t b_uart_read(void *ctx, uint8_t *out, size_t cap) { (void)ctx; return board_uart_read(out, cap); }
static void b_uart_hold(void *ctx) { (void)ctx; board_uart_hold(); }
static void b_uart_kick(void *ctx) { (void)ctx; uart_link_kick(); }
static int b_imu(void *ctx, int16_t g[3], int16_t a[3]) { (void)ctx; return board_imu(g, a); }
static void b_encoders(void *ctx, int32_t c[2]) { (void)ctx; board_encoders(c); }
static void b_currents(void *ctx, uint16_t adc[2]) { (void)ctx; board_currents(adc); }
static int32_t b_pwm_top(void *ctx) { (void)ctx; return board_pwm_top(); }
static void b_pwm(void *ctx, int motor, int32_t counts) { (void)ctx; board_pwm(motor, counts); }
static void b_idle(void *ctx) { (void)ctx; __asm__ volatile("wfi"); }  /* until SysTick or the UART */

twr_board_t board_app = {0, 0, b_micros, b_cycles, b_uart_read, b_uart_hold, b_uart_kick, b_imu,
                         b_encoders, b_currents, b_pwm_top, b_pwm, b_idle, 0};
