/* The stream scheduler and the command watchdog: see twr_runtime.h. */
#include "twr_runtime.h"

void twr_streams_init(twr_streams_t *s)
{
    s->count = 0;
}

static int slot_of(const twr_streams_t *s, uint8_t id)
{
    for (int i = 0; i < s->count; i++)
        if (s->id[i] == id)
            return i;
    return -1;
}

int twr_streams_set_rate(twr_streams_t *s, uint8_t id, float rate_hz, uint32_t now_us)
{
    if (!(rate_hz >= 0.0f && rate_hz <= 1000.0f))
        return -1;
    int i = slot_of(s, id);
    if (i < 0) {
        if (s->count >= TWR_STREAMS_MAX)
            return -1;
        i = s->count++;
        s->id[i] = id;
    }
    s->period_us[i] = rate_hz > 0.0f ? (uint32_t)(1e6f / rate_hz + 0.5f) : 0u;
    s->next_us[i] = now_us;
    return 0;
}

float twr_streams_rate(const twr_streams_t *s, uint8_t id)
{
    const int i = slot_of(s, id);
    return (i < 0 || s->period_us[i] == 0) ? 0.0f : 1e6f / (float)s->period_us[i];
}

int twr_streams_due(twr_streams_t *s, uint32_t now_us, uint8_t *ids, int max)
{
    int n = 0;
    for (int i = 0; i < s->count && n < max; i++) {
        const uint32_t p = s->period_us[i];
        if (p == 0 || (int32_t)(now_us - s->next_us[i]) < 0)
            continue;
        s->next_us[i] += p;
        if ((int32_t)(s->next_us[i] - now_us) < 0) /* fell behind: start afresh from now */
            s->next_us[i] = now_us + p;
        ids[n++] = s->id[i];
    }
    return n;
}

void twr_watchdog_init(twr_watchdog_t *w, uint32_t timeout_us)
{
    w->timeout_us = timeout_us;
    w->last_us = 0;
    w->armed = 0;
}

void twr_watchdog_feed(twr_watchdog_t *w, uint32_t now_us)
{
    w->last_us = now_us;
    w->armed = 1;
}

int twr_watchdog_expired(const twr_watchdog_t *w, uint32_t now_us)
{
    return w->armed && (uint32_t)(now_us - w->last_us) > w->timeout_us;
}

void twr_watchdog_disarm(twr_watchdog_t *w)
{
    w->armed = 0;
}
