#include "twr_device.h"

#include "twr_link.h"
#include "twr_settings.h"
#include "twr_version.h"

typedef char twr_messages_check[(TWR_DEVICE_MESSAGES >= TWR_MESSAGE_COUNT) ? 1 : -1];
typedef char twr_gains_check[(sizeof(twr_set_gains_t) == 4 * (TWR_GAINS_VALUES + 1)) ? 1 : -1];
typedef char twr_calibration_check[(sizeof(twr_set_calibration_t) == 4 * TWR_CALIBRATION_VALUES) ? 1 : -1];

void twr_device_init(twr_device_t *d, uint8_t robot, uint8_t board, int text, uint32_t serial,
                     uint32_t watchdog_us, uint8_t controller, int held)
{
    memset(d, 0, sizeof *d);
    d->robot = robot;
    d->board = board;
    d->text = (uint8_t)(text != 0);
    d->serial = serial;
    const char *v = twr_firmware_version();
    size_t n = strlen(v);
    memcpy(d->firmware, v, n < sizeof d->firmware ? n : sizeof d->firmware);
    twr_rx_init(&d->rx);
    twr_streams_init(&d->streams);
    twr_watchdog_init(&d->watchdog, watchdog_us);
    d->watchdog_ms = (uint16_t)(watchdog_us / 1000u);
    d->controller = controller;
    d->held = (uint8_t)(held != 0);
    twr_device_clear_fault(d);
    twr_settings_defaults(d);
    for (int k = 0; k < 2; k++)  /* ACS712-05B (185 mV/A) on a 3.3 V 12-bit ADC */
        d->current_lsb_a[k] = 3.3f / 4096.0f / d->setting[TWR_SETTING_CURRENT_SENSITIVITY_LEFT_V_PER_A + k];
    d->current_zero[0] = d->current_zero[1] = TWR_ADC_ZERO_NOMINAL;
    d->supply_v = 12.0f;
}

/* ------------------------------------------------------------------ TX */

/* the queue's room a stream may not take: what the UART cannot send of the telemetry is
 * dropped before a reply to the PC (ack, pong, hello) would be */
#define TX_RESERVE_BYTES 512u
#define TX_RESERVE_FRAMES 8u

static int reply(uint8_t id)
{
    return id == TWR_ID_ACK || id == TWR_ID_PONG || id == TWR_ID_HELLO || id == TWR_ID_SETTING;
}

static void queue(twr_device_t *d, uint8_t id, const uint8_t *p, size_t n)
{
    size_t room = (size_t)(TWR_TX_CAP - d->tx_len), frames = TWR_TX_FRAMES - d->tx_frames;
    if (!reply(id)) {
        room = room > TX_RESERVE_BYTES ? room - TX_RESERVE_BYTES : 0;
        frames = frames > TX_RESERVE_FRAMES ? frames - TX_RESERVE_FRAMES : 0;
    }
    if (n == 0 || n > room || frames == 0) {
        int j = twr_message_index(id);
        d->frames_dropped++;  /* the UART has not kept up */
        if (j >= 0) {
            d->dropped[j]++;
            d->seq[j] = (uint16_t)(d->seq[j] + 1u);  /* the PC sees the gap */
        }
        return;
    }
    for (size_t k = 0; k < n; k++) d->tx[(d->tx_head + d->tx_len + k) % TWR_TX_CAP] = p[k];
    d->tx_len = (uint16_t)(d->tx_len + n);
    unsigned slot = (d->tx_first + d->tx_frames) % TWR_TX_FRAMES;
    d->tx_id[slot] = id;
    d->tx_size[slot] = (uint16_t)n;
    d->tx_frames++;
    int i = twr_message_index(id);
    if (i < 0) return;
    d->seq[i] = (uint16_t)(d->seq[i] + 1u);
    d->sent[i]++;
}

size_t twr_device_pop_frame(twr_device_t *d, uint8_t *out, size_t cap, uint8_t *id)
{
    if (d->tx_frames == 0) return 0;
    size_t n = d->tx_size[d->tx_first];
    if (n > cap) return 0;
    *id = d->tx_id[d->tx_first];
    for (size_t k = 0; k < n; k++) out[k] = d->tx[(d->tx_head + k) % TWR_TX_CAP];
    d->tx_head = (uint16_t)((d->tx_head + n) % TWR_TX_CAP);
    d->tx_len = (uint16_t)(d->tx_len - n);
    d->tx_first = (uint8_t)((d->tx_first + 1u) % TWR_TX_FRAMES);
    d->tx_frames--;
    return n;
}

int twr_device_tx_byte(twr_device_t *d, uint8_t *byte)
{
    if (d->tx_len == 0) return 0;
    *byte = d->tx[d->tx_head];
    d->tx_head = (uint16_t)((d->tx_head + 1u) % TWR_TX_CAP);
    d->tx_len--;
    if (--d->tx_size[d->tx_first] == 0) {
        d->tx_first = (uint8_t)((d->tx_first + 1u) % TWR_TX_FRAMES);
        d->tx_frames--;
    }
    return 1;
}

static uint16_t seq_of(const twr_device_t *d, uint8_t id)
{
    int i = twr_message_index(id);
    return i < 0 ? 0 : d->seq[i];
}

void twr_device_send(twr_device_t *d, uint8_t id, const void *msg, uint32_t now_us)
{
    uint8_t buf[TWR_MAX_LINE];
    queue(d, id, buf, twr_encode_message(d->text, id, seq_of(d, id), now_us, msg, buf, sizeof buf));
}

#define SEND(d, name, id, m, now_us) twr_device_send(d, id, m, now_us)

void twr_device_hello(twr_device_t *d, uint32_t now_us)
{
    twr_hello_t m;
    memset(&m, 0, sizeof m);
    m.robot = d->robot;
    m.board = d->board;
    memcpy(m.firmware, d->firmware, sizeof m.firmware);
    m.protocol = TWR_PROTOCOL_VERSION;
    m.serial = d->serial;
    m.fault = d->fault;
    m.fault_detail = d->fault_detail;
    m.reset_cause = d->reset_cause;
    if (d->fault_record.magic == TWR_FAULT_MAGIC) {
        m.fault_pc = d->fault_record.pc;
        m.fault_lr = d->fault_record.lr;
        m.fault_cfsr = d->fault_record.cfsr;
    }
    m.clock = d->clock;
    m.clock_hz = d->clock_hz;
    m.settings = d->settings_state;
    m.settings_seq = d->settings_seq;
    SEND(d, hello, TWR_ID_HELLO, &m, now_us);
}

int twr_device_send_values(twr_device_t *d, uint8_t id, const double *values, uint32_t now_us)
{
    uint8_t buf[TWR_MAX_LINE];
    size_t n = twr_encode_values(d->text, id, seq_of(d, id), now_us, values, buf, sizeof buf);
    if (n == 0) return -1;
    queue(d, id, buf, n);
    return 0;
}

void twr_device_boot(twr_device_t *d)
{
    memset(d->seq, 0, sizeof d->seq);
    for (int k = 0; k < d->streams.count; k++) d->streams.next_us[k] = 0;  /* the clock restarts */
    twr_watchdog_disarm(&d->watchdog);
    twr_device_hello(d, 0);
}

void twr_device_fault(twr_device_t *d, uint8_t fault, uint32_t detail)
{
    d->fault = fault;
    d->fault_detail = detail;
    d->state = TWR_HEARTBEAT_STATE_FAULT;
    d->mode = TWR_SET_MODE_MODE_IDLE;
    d->duty[0] = d->duty[1] = 0.0f;
}

void twr_device_clear_fault(twr_device_t *d)
{
    d->fault = TWR_HELLO_FAULT_NONE;
    d->fault_detail = 0;
    if (d->robot == TWR_HELLO_ROBOT_MOTOR_RIG || d->held) {
        d->mode = TWR_SET_MODE_MODE_IDLE;
        d->state = TWR_HEARTBEAT_STATE_IDLE;
    } else {
        d->mode = TWR_SET_MODE_MODE_RUN;
        d->state = TWR_HEARTBEAT_STATE_RUNNING;
    }
}

/* ------------------------------------------------------------------ RX */

static int runs_law(uint8_t robot, uint8_t law)
{
    for (int k = 0; k < TWR_LAW_COUNT; k++)
        if (TWR_LAWS[k][0] == law && TWR_LAWS[k][1] == robot) return 1;
    return 0;
}

static int takes_gains(uint8_t robot, uint8_t gains)
{
    for (int k = 0; k < TWR_LAW_COUNT; k++)
        if (TWR_LAWS[k][2] == gains && TWR_LAWS[k][1] == robot) return 1;
    return 0;
}

void twr_device_ack(twr_device_t *d, uint8_t id, uint16_t seq, uint8_t status, uint32_t now_us)
{
    twr_ack_t a = {id, seq, status};
    SEND(d, ack, TWR_ID_ACK, &a, now_us);
}

static void ack(twr_device_t *d, const twr_command_t *c, uint8_t status, uint32_t now_us)
{
    twr_device_ack(d, c->id, c->seq, status, now_us);
}

/* get_settings: one setting message each (255: all) */
static uint8_t send_settings(twr_device_t *d, uint8_t index, uint32_t now_us)
{
    if (index != 255u && index >= TWR_SETTING_COUNT) return TWR_ACK_STATUS_BAD_VALUE;
    for (uint8_t k = 0; k < TWR_SETTING_COUNT; k++) {
        if (index != 255u && k != index) continue;
        twr_setting_t m = {k, d->setting[k]};
        SEND(d, setting, TWR_ID_SETTING, &m, now_us);
    }
    return TWR_ACK_STATUS_OK;
}

static void command(twr_device_t *d, const twr_command_t *c, uint32_t now_us)
{
    uint8_t status = TWR_ACK_STATUS_OK;
    twr_watchdog_feed(&d->watchdog, now_us);
    if (d->state == TWR_HEARTBEAT_STATE_FAULT && c->id != TWR_ID_PING && c->id != TWR_ID_SET_STREAM_RATE &&
        c->id != TWR_ID_GET_SETTINGS) {
        if (twr_message_index(c->id) >= 0) ack(d, c, TWR_ACK_STATUS_FAULT, now_us);  /* diagnostics only */
        return;
    }
    if (d->state == TWR_HEARTBEAT_STATE_WATCHDOG)  /* the PC is back */
        d->state = d->mode != TWR_SET_MODE_MODE_IDLE ? TWR_HEARTBEAT_STATE_RUNNING : TWR_HEARTBEAT_STATE_IDLE;
    twr_event_t ev = {c->id, d->mode, d->state, 0, c->seq};
    switch (c->id) {
    case TWR_ID_PING: {
        twr_pong_t p = {c->u.ping.nonce, c->u.ping.pc_t_us};
        if (c->u.ping.nonce == 0) twr_device_hello(d, now_us);  /* nonce 0 also asks who is talking */
        SEND(d, pong, TWR_ID_PONG, &p, now_us);
        return;
    }
    case TWR_ID_SET_MODE:
        d->mode = c->u.set_mode.mode;
        if (d->robot != TWR_HELLO_ROBOT_MOTOR_RIG && runs_law(d->robot, c->u.set_mode.controller))
            d->controller = c->u.set_mode.controller;
        if (d->mode == TWR_SET_MODE_MODE_RUN) d->held = 0;  /* let go */
        if (d->mode == TWR_SET_MODE_MODE_CALIBRATE) d->state = TWR_HEARTBEAT_STATE_CALIBRATING;
        else d->state = d->mode == TWR_SET_MODE_MODE_IDLE ? TWR_HEARTBEAT_STATE_IDLE : TWR_HEARTBEAT_STATE_RUNNING;
        if (d->mode == TWR_SET_MODE_MODE_IDLE) d->duty[0] = d->duty[1] = 0.0f;
        break;
    case TWR_ID_SET_DUTY: {
        float l = c->u.set_duty.duty_left, r = c->u.set_duty.duty_right;
        if (!(l >= -1.0f && l <= 1.0f && r >= -1.0f && r <= 1.0f)) {
            status = TWR_ACK_STATUS_BAD_VALUE;
        } else {
            d->duty[0] = l;
            d->duty[1] = r;
            if (d->mode == TWR_SET_MODE_MODE_IDLE) {
                d->mode = TWR_SET_MODE_MODE_MOTOR_TEST;
                d->state = TWR_HEARTBEAT_STATE_RUNNING;
            }
        }
        break;
    }
    case TWR_ID_SET_STREAM_RATE: {
        float hz = c->u.set_stream_rate.rate_hz;
        if (twr_message_index(c->u.set_stream_rate.msg_id) < 0 ||
            twr_streams_set_rate(&d->streams, c->u.set_stream_rate.msg_id, hz, now_us) != 0)
            status = TWR_ACK_STATUS_BAD_VALUE;
        break;
    }
    case TWR_ID_SET_GAINS: {
        const twr_set_gains_t *g = &c->u.set_gains;
        d->has_gains = 1;
        d->gains_controller = g->controller;
        memcpy(d->gains, &g->k1, sizeof d->gains);
        if (!takes_gains(d->robot, g->controller)) status = TWR_ACK_STATUS_UNSUPPORTED;
        else d->keep_gains = 1;
        break;
    }
    case TWR_ID_SET_CALIBRATION:
        d->has_calibration = d->keep_calibration = 1;
        memcpy(d->calibration, &c->u.set_calibration, sizeof d->calibration);
        break;
    case TWR_ID_SET_CURRENT_ZERO: {  /* 0: the board measures it again */
        const uint16_t z[2] = {c->u.set_current_zero.zero_left, c->u.set_current_zero.zero_right};
        for (int k = 0; k < 2; k++)
            if (z[k] > 4095u) status = TWR_ACK_STATUS_BAD_VALUE;
        if (status == TWR_ACK_STATUS_OK)
            for (int k = 0; k < 2; k++) {
                d->current_zero[k] = z[k];
                d->setting[TWR_SETTING_CURRENT_ZERO_LEFT + k] = (float)z[k];  /* a save keeps it */
            }
        break;
    }
    case TWR_ID_SET_SETTING:
        if (twr_settings_check(c->u.set_setting.index, c->u.set_setting.value) != 0) status = TWR_ACK_STATUS_BAD_VALUE;
        else d->setting[c->u.set_setting.index] = c->u.set_setting.value;  /* the program applies it */
        break;
    case TWR_ID_GET_SETTINGS:
        status = send_settings(d, c->u.get_settings.index, now_us);
        break;
    case TWR_ID_SAVE_SETTINGS:  /* the program writes the flash, then acks */
        d->save_action = c->u.save_settings.action;
        if (d->n_events < TWR_EVENTS_MAX) d->events[d->n_events++] = ev;
        else ack(d, c, TWR_ACK_STATUS_REJECTED, now_us);
        return;
    case TWR_ID_BENCH_STEP:
        d->bench_step = c->u.bench_step.step;
        break;
    case TWR_ID_PIL_SENSORS:  /* a PIL board reads these on its plant's UART, never here */
        status = TWR_ACK_STATUS_UNSUPPORTED;
        break;
    default:
        return;
    }
    ev.status = status;
    if (d->n_events < TWR_EVENTS_MAX) d->events[d->n_events++] = ev;
    ack(d, c, status, now_us);
}

void twr_device_rx(twr_device_t *d, const uint8_t *data, size_t n, uint32_t now_us)
{
    twr_command_t c;
    for (size_t k = 0; k < n; k++)
        if (twr_rx_byte(&d->rx, data[k], &c)) command(d, &c, now_us);
}

int twr_device_events(twr_device_t *d, twr_event_t *out, int max)
{
    int n = d->n_events < max ? d->n_events : max;
    memcpy(out, d->events, (size_t)n * sizeof *out);
    d->n_events = 0;
    return n;
}

uint32_t twr_device_rx_errors(const twr_device_t *d)
{
    return d->rx.crc_errors + d->rx.unknown_ids;
}

uint32_t twr_device_dropped(const twr_device_t *d, uint8_t id)
{
    int i = twr_message_index(id);
    return i < 0 ? 0 : d->dropped[i];
}

uint32_t twr_device_sent(const twr_device_t *d, int id)
{
    if (id >= 0) {
        int i = twr_message_index((unsigned)id);
        return i < 0 ? 0 : d->sent[i];
    }
    uint32_t n = 0;
    for (int i = 0; i < TWR_MESSAGE_COUNT; i++) n += d->sent[i];
    return n;
}

int twr_device_set_rate(twr_device_t *d, uint8_t id, float hz, uint32_t now_us)
{
    if (twr_message_index(id) < 0) return -1;
    return twr_streams_set_rate(&d->streams, id, hz, now_us);
}

/* ------------------------------------------------------------------ the tick */

void twr_device_rig_sensors(twr_device_t *d, int32_t count, uint16_t adc)
{
    d->encoder[0] = count;
    d->adc_sum += adc;
    d->adc_n++;
    d->adc_last = adc;
}

static void rig_sample(twr_device_t *d, uint32_t now_us)
{
    /* the ADC averaged over the sample period (oversampling behind an anti-alias filter):
     * the PWM's ripple does not alias into the reading */
    float mean = d->adc_n ? (float)d->adc_sum / (float)d->adc_n : (float)d->adc_last;
    twr_motor_sample_t m = {d->duty[0], (mean - (float)d->current_zero[0]) * d->current_lsb_a[0], d->encoder[0],
                            d->supply_v};
    d->adc_sum = 0;
    d->adc_n = 0;
    SEND(d, motor_sample, TWR_ID_MOTOR_SAMPLE, &m, now_us);
}

int twr_device_tick(twr_device_t *d, uint32_t now_us, uint8_t *ids, int max)
{
    uint8_t due[TWR_STREAMS_MAX];
    int n = 0;
    if (d->state != TWR_HEARTBEAT_STATE_WATCHDOG && d->state != TWR_HEARTBEAT_STATE_FALLEN &&
        d->state != TWR_HEARTBEAT_STATE_FAULT &&
        twr_watchdog_expired(&d->watchdog, now_us)) {
        d->state = TWR_HEARTBEAT_STATE_WATCHDOG;  /* the PC fell silent: stop the motors */
        d->watchdog_trips++;
        d->duty[0] = d->duty[1] = 0.0f;
    }
    int k = twr_streams_due(&d->streams, now_us, due, TWR_STREAMS_MAX);
    for (int i = 0; i < k; i++) {
        if (due[i] == TWR_ID_HEARTBEAT) {
            twr_heartbeat_t m = {(float)now_us * 1e-6f, d->state, d->watchdog_ms};
            SEND(d, heartbeat, TWR_ID_HEARTBEAT, &m, now_us);
        } else if (due[i] == TWR_ID_DEVICE_STATS) {
            twr_device_stats_t m = {twr_device_sent(d, -1), d->frames_dropped, d->watchdog_trips,
                                    twr_device_rx_errors(d), d->rx_overruns, d->uart_overruns, d->fault,
                                    d->fault_detail, d->current_zero[0], d->current_zero[1],
                                    d->supply_measured ? d->supply_v : 0.0f};
            SEND(d, device_stats, TWR_ID_DEVICE_STATS, &m, now_us);
        } else if (due[i] == TWR_ID_MOTOR_SAMPLE && d->robot == TWR_HELLO_ROBOT_MOTOR_RIG) {
            rig_sample(d, now_us);
        } else if (n < max) {
            ids[n++] = due[i];
        }
    }
    return n;
}
