/* The twmr's program, the Due's, on this board layer, linked with the Due's soft-float
 * core for a Cortex-M3: QEMU has no SAM3X, but its Netduino 2 (-M netduino2, an STM32F205)
 * is a Cortex-M3 with this USART1, SysTick and memory map, so the code the Due runs
 * executes on the Due's instruction set.  main is the board's set-up and the core's main
 * loop (twr_app.c): the 1 ms reading (the MPU9250, the encoders, the currents), after the
 * still period the attitude and control tasks every 10 ms, the link every 1 ms, in the
 * text dialect. */
#include "board.h"
#include "board_app.h"
#include "uart_link.h"
#include "twr_app.h"
#include "twr_link.h"
#include "twr_version.h"

static twr_app_t app;
TWR_IMAGE_ID("twmr", "stm32f205", "qemu");


int main(void)
{
    board_init(BOARD_BAUD);
    board_app.cpu_hz = board_clock_hz;
    board_app.clock = board_clock_source;
    uart_link_init(&app.dev);
    twr_app_init(&app, &board_app, TWR_HELLO_ROBOT_TWMR, TWR_HELLO_BOARD_STM32F205, board_serial());
    for (;;) twr_app_step(&app);  /* the core's main loop, the Due's program's tasks */
}
