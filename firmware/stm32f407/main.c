/* The STM32F407 images: the board (board.c) under the portable core.  SysTick's 125 us
 * paces the pendulum's cooperative scheduler (Section 5.4): the gyro task reads the
 * MPU9250 every 125 us, the accelerometer task every 1 ms hands the reading and the gyro
 * reads' mean to the program and ticks the link, attitude and control run every 10 ms,
 * telemetry goes out as each stream falls due and system reports the tasks' utilisation
 * from the cycle counter.  The motor rig's image (TWR_ROBOT=2) reads its encoder and its
 * current ADC every 1 ms instead.  The UART's bytes reach the firmware as they arrive;
 * its frames leave from the TXE interrupt; the commands it acted on go to the program.
 *
 * The processor-in-the-loop image (TWR_PIL=1, the pendulum only) takes its sensors from
 * the PC's plant instead, on USART2: each pil_sensors frame is one 1 ms tick (the board's
 * clock reads its tick number in ms), run as the SITL runs it (the reading, every tenth
 * tick the attitude and control tasks, the link's tick and telemetry), and is answered by
 * pil_actuators with the PWM the tick left. */
#include "board.h"
#include "uart_link.h"
#include "twr_defaults.h"
#include "twr_device.h"
#include "twr_link.h"
#include "twr_twip.h"

#include "twr_rx.h"

#ifndef TWR_ROBOT
#define TWR_ROBOT TWR_HELLO_ROBOT_MOTOR_RIG
#endif
#ifndef TWR_PIL
#define TWR_PIL 0
#endif

static twr_device_t dev;
static twr_twip_t twip;
static twr_tasks_t tasks;
static twr_readings_t readings;
static int32_t gyro_sum[3];
static uint32_t gyro_reads, boot_ms;
/* the UART's bytes to the link, and the commands it acted on to the program */
static void link_rx(const uint8_t *rx, size_t n, uint32_t now_us)
{
    twr_event_t ev[TWR_EVENTS_MAX];
    int m = uart_link_rx(rx, n, now_us, ev, TWR_EVENTS_MAX);
    for (int k = 0; k < m; k++)
        if (TWR_ROBOT == TWR_HELLO_ROBOT_TWIP) twr_twip_event(&twip, &dev, &ev[k]);
}

static void twip_init(void)
{
    twr_twip_sofc_t sofc;
    twr_triad_t gyro, accel;
    static const float none[6] = {0, 0, 0, 0, 0, 0}, zero[3] = {0, 0, 0};
    const float gs[3] = {TWR_GYRO_SCALE, TWR_GYRO_SCALE, TWR_GYRO_SCALE};
    const float as[3] = {TWR_ACCEL_SCALE, TWR_ACCEL_SCALE, TWR_ACCEL_SCALE};
    twr_twip_sofc_init(&sofc, TWR_SOFC_A, TWR_SOFC_B, TWR_SOFC_E, TWR_SOFC_K1, TWR_SOFC_K2, TWR_SOFC_L_ZETA,
                       TWR_SOFC_L_XI, TWR_SOFC_DELTA, TWR_SOFC_RHO, TWR_SOFC_EPS, 0.0f);
    twr_triad_set(&gyro, gs, none, 6, zero);
    twr_triad_set(&accel, as, none, 3, zero);
    twr_twip_init(&twip, &TWR_TWIP_SMC, &sofc, &TWR_MOTOR, &gyro, &accel, TWR_MAHONY_KP,
                  TWR_MAHONY_KP_BALANCE, TWR_MAHONY_KI, TWR_FALLEN_RAD, TWR_COUNTS_PER_REV);
    readings.gyro_fs_dps = TWR_GYRO_FS_DPS;
    readings.accel_fs_g = TWR_ACCEL_FS_G;
    twr_device_set_rate(&dev, TWR_ID_IMU_RAW, 100.0f, 0);
    twr_device_set_rate(&dev, TWR_ID_ATTITUDE, 20.0f, 0);
    twr_device_set_rate(&dev, TWR_ID_TWIP_STATE, 20.0f, 0);
    twr_device_set_rate(&dev, TWR_ID_ENCODERS, 20.0f, 0);
    twr_device_set_rate(&dev, TWR_ID_MOTOR, 20.0f, 0);
    twr_device_set_rate(&dev, TWR_ID_SYSTEM, 10.0f, 0);
}

/* the 1 ms task: the accelerometer (with the gyro reads' mean), the link's tick, the
 * program's messages */
static void accel_task(uint32_t now_us)
{
    uint8_t due[TWR_STREAMS_MAX];
    int16_t g[3], a[3];
    if (TWR_ROBOT == TWR_HELLO_ROBOT_TWIP && board_imu(g, a)) {
        for (int k = 0; k < 3; k++) {
            readings.gyro[k] = gyro_reads ? (int16_t)(gyro_sum[k] / (int32_t)gyro_reads) : g[k];
            readings.accel[k] = a[k];
            gyro_sum[k] = 0;
        }
        gyro_reads = 0;
        twr_twip_read(&twip, readings.gyro, readings.accel);
        if (boot_ms < TWR_BOOT_STILL_MS && ++boot_ms == TWR_BOOT_STILL_MS) twr_twip_boot(&twip);
    }
    board_encoders(readings.encoder);
    board_currents(readings.current_adc);
    board_uart_hold();
    if (TWR_ROBOT == TWR_HELLO_ROBOT_MOTOR_RIG)
        twr_device_rig_sensors(&dev, readings.encoder[0], readings.current_adc[0]);
    int n = twr_device_tick(&dev, now_us, due, TWR_STREAMS_MAX);
    for (int k = 0; k < n; k++) {
        if (due[k] == TWR_ID_SYSTEM) twr_twip_system(&tasks, &dev, board_clock_hz, now_us);
        else twr_twip_send(&twip, &dev, due[k], &readings, now_us);
    }
    uart_link_kick();
}

#if TWR_PIL
/* the processor in the loop: USART2's pil_sensors frames, one 1 ms tick each, each answered
 * by pil_actuators; the clock is the PC's (tick x 1 ms), the telemetry goes out on USART1 */
static void pil_loop(void)
{
    static twr_rx_t pil;
    twr_command_t c;
    uint8_t rx[64], frame[TWR_MAX_ENCODED];
    uint32_t now = 0;
    twr_rx_init(&pil);
    for (;;) {
        size_t n = board_uart_read(rx, sizeof rx);
        if (n) link_rx(rx, n, now);
        n = board_pil_read(rx, sizeof rx);
        for (size_t k = 0; k < n; k++) {
            if (!twr_rx_byte(&pil, rx[k], &c) || c.id != TWR_ID_PIL_SENSORS) continue;
            const twr_pil_sensors_t *s = &c.u.pil_sensors;
            const int16_t g[3] = {s->gx, s->gy, s->gz}, a[3] = {s->ax, s->ay, s->az};
            for (int i = 0; i < 3; i++) {
                readings.gyro[i] = g[i];
                readings.accel[i] = a[i];
            }
            readings.encoder[0] = s->enc_left;
            readings.encoder[1] = s->enc_right;
            readings.current_adc[0] = s->adc_left;
            readings.current_adc[1] = s->adc_right;
            int32_t top = board_pwm_top(), pwm[2];
            board_uart_hold();
            uint32_t start = board_cycles();
            twr_twip_tick(&twip, &dev, &tasks, &readings, s->tick, TWR_BOOT_STILL_MS, board_clock_hz, top, pwm);
            uint32_t cycles = board_cycles() - start;  /* the tick, less the emulator's synchronous sends */
            uart_link_kick();
            twr_tasks_spent(&tasks, TWR_TASK_ACCEL, cycles);
            now = (s->tick + 1u) * 1000u;
            twr_pil_actuators_t out = {s->tick, pwm[0], pwm[1], top, cycles};
            board_pil_write(frame, twr_pack_pil_actuators(frame, (uint16_t)s->tick, now, &out));
        }
        if (!n) __asm__ volatile("wfi");  /* until the PC's next tick or command */
    }
}
#endif

int main(void)
{
    uint8_t rx[64];
    board_init(BOARD_BAUD, TWR_ROBOT == TWR_HELLO_ROBOT_TWIP ? TWR_GYRO_FS_DPS : 500u);
    uart_link_init(&dev);
#if TWR_PIL
    board_pil_init(BOARD_BAUD);  /* before hello: the PC starts the ticks when it sees hello */
#endif
    twr_device_init(&dev, TWR_ROBOT, TWR_HELLO_BOARD_STM32F407, 0, board_serial(),
                    TWR_WATCHDOG_MS * 1000u, TWR_SET_MODE_CONTROLLER_SMC, 0);
    if (TWR_ROBOT == TWR_HELLO_ROBOT_TWIP) twip_init();
    else twr_device_set_rate(&dev, TWR_ID_MOTOR_SAMPLE, 100.0f, 0);
    twr_device_set_rate(&dev, TWR_ID_HEARTBEAT, 1.0f, 0);
    twr_device_set_rate(&dev, TWR_ID_DEVICE_STATS, 1.0f, 0);
    twr_device_boot(&dev);
    twr_tasks_init(&tasks, board_micros());
    uart_link_kick();
#if TWR_PIL
    pil_loop();
#endif
    uint32_t seen = board_ticks();
    for (;;) {
        size_t n = board_uart_read(rx, sizeof rx);
        if (n) link_rx(rx, n, board_micros());
        if (board_ticks() == seen) {
            __asm__ volatile("wfi");  /* until the next interrupt: SysTick or the UART */
            continue;
        }
        seen = board_ticks();
        uint32_t now = board_micros();
        unsigned due = twr_tasks_due(&tasks, now);
        for (int task = 0; task < TWR_TASKS; task++) {
            if (!(due & (1u << task))) continue;
            uint32_t start = board_cycles();
            if (task == TWR_TASK_GYRO && TWR_ROBOT == TWR_HELLO_ROBOT_TWIP) {
                int16_t g[3], a[3];
                if (board_imu(g, a)) {
                    for (int k = 0; k < 3; k++) gyro_sum[k] += g[k];
                    gyro_reads++;
                }
            } else if (task == TWR_TASK_ACCEL) {
                accel_task(now);
            } else if (TWR_ROBOT == TWR_HELLO_ROBOT_TWIP && boot_ms >= TWR_BOOT_STILL_MS) {
                if (task == TWR_TASK_ATTITUDE) twr_twip_attitude(&twip, &dev);
                if (task == TWR_TASK_CONTROL)
                    twr_twip_control(&twip, &dev, readings.encoder[0], readings.encoder[1], 0);
            }
            if (task == TWR_TASK_ACCEL || task == TWR_TASK_CONTROL) {
                int32_t top = board_pwm_top();
                for (int k = 0; k < 2; k++) board_pwm(k, (int32_t)(dev.duty[k] * (float)top));
            }
            twr_tasks_spent(&tasks, task, board_cycles() - start);
        }
    }
}
