/* The telemetry UART between the board layer and the core's device, shared by the mains:
 * the UART interrupt sends from the device's queue, received bytes go to the device, and
 * the commands it acted on come back as events for the main's program. */
#ifndef UART_LINK_H
#define UART_LINK_H

#include <stddef.h>
#include <stdint.h>

#include "twr_device.h"

void uart_link_init(twr_device_t *d);  /* the device the UART serves; before the first kick */
void uart_link_kick(void);             /* send what the device queued (board_uart_kick) */
/* bytes received at now_us to the device; returns how many events (at most max) it gave */
int uart_link_rx(const uint8_t *rx, size_t n, uint32_t now_us, twr_event_t *ev, int max);

#endif
