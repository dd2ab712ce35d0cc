/* The twmr's program, the Due's, on this board layer, linked with the Due's soft-float
 * core for a Cortex-M3: QEMU has no SAM3X, but its Netduino 2 (-M netduino2, an STM32F205)
 * is a Cortex-M3 with this USART1, SysTick and memory map, so the code the Due runs
 * executes on the Due's instruction set.  main is the board's set-up and the core's main
 * loop (twr_app.c): the 1 ms reading (the MPU9250, the encoders, the currents), after the
 * still period the attitude and control tasks every 10 ms, the link every 1 ms, in the
 * text dialect. */
#include "board.h"
#include "uart_link.h"
#include "twr_app.h"
#include "twr_link.h"

static twr_app_t app;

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

static twr_board_t board = {0, 0, b_micros, b_cycles, b_uart_read, b_uart_hold, b_uart_kick, b_imu,
                            b_encoders, b_currents, b_pwm_top, b_pwm, b_idle, 0};

int main(void)
{
    board_init(BOARD_BAUD, 500u);
    board.cpu_hz = board_clock_hz;
    uart_link_init(&app.dev);
    twr_app_init(&app, &board, TWR_HELLO_ROBOT_TWMR, TWR_HELLO_BOARD_STM32F205, board_serial());
    for (;;) twr_app_step(&app);  /* the core's main loop, the Due's program's tasks */
}
