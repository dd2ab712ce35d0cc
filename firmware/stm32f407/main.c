/* The STM32F407 image: the board (board.c) under the portable core.  The 125 µs SysTick
 * paces the loop; every 1 ms the sensors are read, the firmware ticks and its duty goes
 * to the PWM.  The UART's bytes reach the firmware as they arrive; its frames leave from
 * the TXE interrupt.  Built for the motor rig (TWR_ROBOT=2, the default). */
#include "board.h"
#include "twr_device.h"
#include "twr_link.h"

#ifndef TWR_ROBOT
#define TWR_ROBOT TWR_HELLO_ROBOT_MOTOR_RIG
#endif
#define WATCHDOG_US 500000u
#define UID ((volatile const uint32_t *)0x1FFF7A10u)  /* the chip's 96-bit unique id */

static twr_device_t dev;

/* the UART interrupt's source: the firmware's queue (TXEIE is off while main touches it) */
static int next_byte(uint8_t *byte)
{
    return twr_device_tx_byte(&dev, byte);
}

static uint32_t serial_number(void)
{
    return UID[0] ^ UID[1] ^ UID[2];
}

int main(void)
{
    uint8_t rx[64], due[TWR_STREAMS_MAX];
    board_init(BOARD_BAUD, 500);
    twr_device_init(&dev, TWR_ROBOT, TWR_HELLO_BOARD_STM32F407, 0, serial_number(), WATCHDOG_US, 0, 0);
    twr_device_set_rate(&dev, TWR_ID_MOTOR_SAMPLE, 100.0f, 0);
    twr_device_set_rate(&dev, TWR_ID_HEARTBEAT, 1.0f, 0);
    twr_device_set_rate(&dev, TWR_ID_DEVICE_STATS, 1.0f, 0);
    twr_device_boot(&dev);
    board_uart_kick(next_byte);
    uint32_t next_ms = board_ticks() + 8u;
    for (;;) {
        size_t n = board_uart_read(rx, sizeof rx);
        if (n) {
            board_uart_hold();
            twr_device_rx(&dev, rx, n, board_micros());
            board_uart_kick(next_byte);
        }
        if ((int32_t)(board_ticks() - next_ms) >= 0) {  /* the 1 ms task */
            next_ms += 8u;
            int32_t enc[2];
            uint16_t adc[2];
            board_encoders(enc);
            board_currents(adc);
            board_uart_hold();
            twr_device_rig_sensors(&dev, enc[0], adc[0]);
            twr_device_tick(&dev, board_micros(), due, TWR_STREAMS_MAX);
            board_uart_kick(next_byte);
            int32_t top = board_pwm_top();
            for (int k = 0; k < 2; k++) board_pwm(k, (int32_t)(dev.duty[k] * (float)top));
        }
        __asm__ volatile("wfi");  /* until the next interrupt: SysTick or the UART */
    }
}
