/* The twmr's program, the Due's, on this board layer, linked with the Due's soft-float
 * core for a Cortex-M3: QEMU has no SAM3X, but its Netduino 2 (-M netduino2, an STM32F205)
 * is a Cortex-M3 with this USART1, SysTick and memory map, so the code the Due runs
 * executes on the Due's instruction set.  The 1 ms task is the sketch's: the MPU9250, the
 * program's reading, every tenth tick after the still period the attitude and control
 * tasks, the PWM, the link's tick and the program's telemetry, in the text dialect. */
#include "board.h"
#include "uart_link.h"
#include "twr_defaults.h"
#include "twr_device.h"
#include "twr_link.h"
#include "twr_twmr.h"

static twr_device_t dev;
static twr_twmr_t prog;
static twr_readings_t readings;

static void link_rx(const uint8_t *rx, size_t n, uint32_t now_us)
{
    twr_event_t ev[TWR_EVENTS_MAX];
    int m = uart_link_rx(rx, n, now_us, ev, TWR_EVENTS_MAX);
    for (int k = 0; k < m; k++) twr_twmr_event(&prog, &dev, &ev[k]);
}

static void task_1ms(uint32_t now_us, uint32_t *boot_ms, uint32_t *ticks)
{
    uint8_t due[TWR_STREAMS_MAX];
    board_imu(readings.gyro, readings.accel);
    board_encoders(readings.encoder);
    board_currents(readings.current_adc);
    twr_twmr_read(&prog, readings.gyro, readings.accel);
    if (*boot_ms < TWR_BOOT_STILL_MS && ++*boot_ms == TWR_BOOT_STILL_MS) twr_twmr_boot(&prog, TWR_CIRCLE_Q0[2]);
    board_uart_hold();
    if (*boot_ms >= TWR_BOOT_STILL_MS && ++*ticks % 10u == 0)
        twr_twmr_control(&prog, &dev, readings.encoder[0], readings.encoder[1], 0);
    int32_t top = board_pwm_top();
    for (int k = 0; k < 2; k++) board_pwm(k, (int32_t)(dev.duty[k] * (float)top));
    int n = twr_device_tick(&dev, now_us, due, TWR_STREAMS_MAX);
    for (int k = 0; k < n; k++) twr_twmr_send(&prog, &dev, due[k], &readings, now_us);
    uart_link_kick();
}

int main(void)
{
    uint8_t rx[64];
    uint32_t boot_ms = 0, ticks = 0;
    board_init(BOARD_BAUD, TWR_TWMR_GYRO_FS_DPS);
    uart_link_init(&dev);
    readings.gyro_fs_dps = TWR_TWMR_GYRO_FS_DPS;
    readings.accel_fs_g = TWR_ACCEL_FS_G;
    twr_twmr_setup(&prog, &dev, TWR_HELLO_BOARD_STM32F205, board_serial());
    uart_link_kick();
    uint32_t next_ms = board_micros();
    for (;;) {
        size_t n = board_uart_read(rx, sizeof rx);
        uint32_t now = board_micros();
        if (n) link_rx(rx, n, now);
        if ((int32_t)(now - next_ms) < 0) {
            __asm__ volatile("wfi");  /* until SysTick or the UART */
            continue;
        }
        next_ms += 1000u;
        task_1ms(now, &boot_ms, &ticks);
    }
}
