/* The link runtime and the device's state machine, the same on every board: commands
 * in either dialect with their ack, ping/pong and hello, the command watchdog, each
 * message streamed at its rate, heartbeat and device_stats, and the frames queued for
 * the UART.  The board calls twr_device_rx with the bytes its UART received,
 * twr_device_tick every 1 ms, and sends what twr_device_tx_byte (interrupt) or
 * twr_device_pop_frame (host) gives it.  The motor rig's program is here too: its PWM
 * duty and its motor_sample from the encoder and the current ADC. */
#ifndef TWR_DEVICE_H
#define TWR_DEVICE_H

#include <stddef.h>
#include <stdint.h>

#include "twr_board.h"
#include "twr_link.h"
#include "twr_runtime.h"
#include "twr_rx.h"

#define TWR_DEVICE_MESSAGES 32  /* per-message counters (at least TWR_MESSAGE_COUNT) */
#define TWR_TX_CAP 4096         /* bytes queued for the UART */
#define TWR_TX_FRAMES 96        /* frames queued for the UART */
#define TWR_EVENTS_MAX 8        /* commands the board's program has yet to see */
#define TWR_GAINS_VALUES 14     /* set_gains' numbers, catalog order */
#define TWR_CALIBRATION_VALUES 26  /* set_calibration's numbers, catalog order */
#define TWR_ADC_ZERO_NOMINAL 2048u  /* a current sensor at mid-supply on a 12-bit ADC */

/* One command the device acted on, for the board's program. */
typedef struct {
    uint8_t id;          /* the command's msg id */
    uint8_t mode;        /* the device's mode before it (TWR_SET_MODE_MODE_*) */
    uint8_t state;       /* its state before it (TWR_HEARTBEAT_STATE_*) */
    uint8_t status;      /* what its ack said (TWR_ACK_STATUS_*); save_settings: the program acks */
    uint16_t seq;        /* the command's seq (for an ack the program sends) */
} twr_event_t;

typedef struct {
    /* who it is (hello) */
    uint8_t robot, board, text;  /* text: speaks the text dialect, else binary */
    uint32_t serial;
    char firmware[12];           /* hello's: the build's version (twr_version.h) */
    /* the link */
    twr_rx_t rx;
    twr_streams_t streams;
    twr_watchdog_t watchdog;
    uint16_t watchdog_ms;
    uint16_t seq[TWR_DEVICE_MESSAGES];
    uint32_t sent[TWR_DEVICE_MESSAGES];
    uint32_t dropped[TWR_DEVICE_MESSAGES];  /* frames the full queue refused, by message */
    uint32_t frames_dropped, watchdog_trips;
    /* the state machine */
    uint8_t mode, state, controller, held;
    /* the fault state (TWR_HELLO_FAULT_*: none, or the check that failed), the last reset,
     * the clock, what the UART lost (hello and device_stats report them) */
    uint8_t fault, reset_cause, clock;
    uint32_t fault_detail, clock_hz;
    twr_fault_record_t fault_record;
    uint32_t rx_overruns, uart_overruns;
    float duty[2];                        /* what the PWM drives, -1 .. 1 */
    uint8_t has_gains, gains_controller;  /* the last set_gains */
    float gains[TWR_GAINS_VALUES];
    uint8_t has_calibration;              /* the last set_calibration */
    float calibration[TWR_CALIBRATION_VALUES];
    /* the settings (twr_settings.h): each setting's value in force, whether a save keeps the
     * calibration and gains in force, what the boot found in flash, the bench step asked */
    float setting[TWR_SETTING_COUNT];
    uint8_t keep_calibration, keep_gains, settings_state, bench_step, save_action;
    uint32_t settings_seq;
    twr_event_t events[TWR_EVENTS_MAX];
    uint8_t n_events;
    /* the UART's queue: a byte ring and the frames in it */
    uint8_t tx[TWR_TX_CAP];
    uint16_t tx_head, tx_len;
    uint8_t tx_id[TWR_TX_FRAMES];
    uint16_t tx_size[TWR_TX_FRAMES];
    uint8_t tx_first, tx_frames;
    /* the motor rig: the current ADC's mean over each sample period */
    int32_t encoder[2];                   /* counts */
    float current_lsb_a[2];               /* each current sensor's LSB [A] */
    float supply_v;                       /* the bridges' supply [V]: measured, else the nominal 12 */
    uint8_t supply_measured;
    uint16_t current_zero[2];             /* each current sensor's ADC counts at 0 A */
    int32_t adc_sum;
    uint16_t adc_n, adc_last;
} twr_device_t;

/* robot, board: TWR_HELLO_ROBOT_*, TWR_HELLO_BOARD_*; controller: set_mode's; held: someone
 * holds the robot until set_mode run (idle until then) */
void twr_device_init(twr_device_t *d, uint8_t robot, uint8_t board, int text, uint32_t serial,
                     uint32_t watchdog_us, uint8_t controller, int held);
/* the board's clock starts at 0 (power-up or reset): counters restart, hello is sent */
void twr_device_boot(twr_device_t *d);
/* the fault state: outputs off, every command but ping and set_stream_rate refused (ack
 * fault) until the next boot; fault is TWR_HELLO_FAULT_*, detail its numbers */
void twr_device_fault(twr_device_t *d, uint8_t fault, uint32_t detail);
/* out of it (a boot checks again): the mode and state the device starts in */
void twr_device_clear_fault(twr_device_t *d);
/* bytes the UART received, at now_us */
void twr_device_rx(twr_device_t *d, const uint8_t *data, size_t n, uint32_t now_us);
/* the commands acted on since the last call (at most max); then none */
int twr_device_events(twr_device_t *d, twr_event_t *out, int max);
/* stream message id at hz (0 stops it): 0, or -1 when it cannot */
int twr_device_set_rate(twr_device_t *d, uint8_t id, float hz, uint32_t now_us);
/* the 1 ms tick: the watchdog, then the streams due: heartbeat, device_stats and the
 * rig's motor_sample are sent, the others' ids go to ids (at most max) for the board's
 * program to send; returns how many */
int twr_device_tick(twr_device_t *d, uint32_t now_us, uint8_t *ids, int max);
/* queue message id from its field values in catalog order (enums by number) */
int twr_device_send_values(twr_device_t *d, uint8_t id, const double *values, uint32_t now_us);
/* queue message id from its struct msg (twr_<message>_t) */
void twr_device_send(twr_device_t *d, uint8_t id, const void *msg, uint32_t now_us);
/* queue hello */
void twr_device_hello(twr_device_t *d, uint32_t now_us);
/* queue an ack (a command the program finishes: save_settings) */
void twr_device_ack(twr_device_t *d, uint8_t id, uint16_t seq, uint8_t status, uint32_t now_us);
/* one queued frame into out (cap bytes): its length and msg id, 0 when none is queued */
size_t twr_device_pop_frame(twr_device_t *d, uint8_t *out, size_t cap, uint8_t *id);
/* one queued byte for the UART: 1, or 0 when the queue is empty */
int twr_device_tx_byte(twr_device_t *d, uint8_t *byte);
/* received commands rejected (CRC, unknown id) */
uint32_t twr_device_rx_errors(const twr_device_t *d);
/* the frames of message id the full queue refused since power-up */
uint32_t twr_device_dropped(const twr_device_t *d, uint8_t id);
/* the frames sent since power-up, of message id (-1: all) */
uint32_t twr_device_sent(const twr_device_t *d, int id);
/* the rig's sensors this tick: the encoder [count] and the current ADC [count] */
void twr_device_rig_sensors(twr_device_t *d, int32_t count, uint16_t adc);

#endif
