/* The core's board interface over the STM32 board layer (board_app.c); its cpu_hz is set
 * once board_init has the clock. */
#ifndef TWR_STM32_BOARD_APP_H
#define TWR_STM32_BOARD_APP_H

#include "twr_board.h"

extern twr_board_t board_app;

#endif
