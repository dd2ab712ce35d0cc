#include "twr_settings.h"

#include <string.h>

#include "twr_link.h"

uint32_t twr_crc32(uint32_t crc, const uint8_t *data, size_t n)
{
    crc = ~crc;
    for (size_t k = 0; k < n; k++) {
        crc ^= data[k];
        for (int b = 0; b < 8; b++) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

void twr_settings_defaults(twr_device_t *d)
{
    memcpy(d->setting, TWR_SETTING_DEFAULT, sizeof d->setting);
    d->keep_calibration = d->keep_gains = 0;
}

int twr_settings_check(uint8_t index, float value)
{
    if (index >= TWR_SETTING_COUNT) return -1;
    if (!(value >= TWR_SETTING_LOW[index] && value <= TWR_SETTING_HIGH[index])) return -1;  /* NaN too */
    uint8_t kind = TWR_SETTING_KIND[index];
    if (kind != TWR_SETTING_KIND_NUMBER && value != (float)(int32_t)value) return -1;
    if (kind == TWR_SETTING_KIND_SIGN && value == 0.0f) return -1;
    return 0;
}

static uint32_t f2w(float f)
{
    uint32_t w;
    memcpy(&w, &f, sizeof w);
    return w;
}

static float w2f(uint32_t w)
{
    float f;
    memcpy(&f, &w, sizeof f);
    return f;
}

static uint32_t crc_words(const uint32_t *w, size_t n)
{
    uint32_t crc = 0;
    for (size_t k = 0; k < n; k++) {
        uint8_t b[4] = {(uint8_t)w[k], (uint8_t)(w[k] >> 8), (uint8_t)(w[k] >> 16), (uint8_t)(w[k] >> 24)};
        crc = twr_crc32(crc, b, 4);
    }
    return crc;
}

/* d's settings as one block, sequence number seq */
static void pack(const twr_device_t *d, uint32_t seq, uint32_t *w)
{
    size_t i = 0;
    w[i++] = TWR_SETTINGS_MAGIC;
    w[i++] = (TWR_SETTINGS_LAYOUT << 16) | TWR_SETTINGS_WORDS;
    w[i++] = seq;
    for (int k = 0; k < TWR_SETTING_COUNT; k++) w[i++] = f2w(d->setting[k]);
    w[i++] = (uint32_t)d->keep_calibration | (uint32_t)d->keep_gains << 8 | (uint32_t)d->gains_controller << 16 |
             (uint32_t)d->controller << 24;
    for (int k = 0; k < TWR_CALIBRATION_VALUES; k++) w[i++] = f2w(d->calibration[k]);
    for (int k = 0; k < TWR_GAINS_VALUES; k++) w[i++] = f2w(d->gains[k]);
    w[i] = crc_words(w, i);
}

/* a slot's block: TWR_HELLO_SETTINGS_LOADED when valid, EMPTY when erased, OLD_LAYOUT, CORRUPT */
static uint8_t judge(const uint32_t *w)
{
    if (w[0] == 0xFFFFFFFFu && w[1] == 0xFFFFFFFFu && w[2] == 0xFFFFFFFFu) return TWR_HELLO_SETTINGS_EMPTY;
    if (w[0] != TWR_SETTINGS_MAGIC) return TWR_HELLO_SETTINGS_CORRUPT;
    if (w[1] != ((TWR_SETTINGS_LAYOUT << 16) | TWR_SETTINGS_WORDS)) {
        /* an older layout's block is whole when its own length's CRC holds */
        uint32_t n = w[1] & 0xFFFFu;
        if (n >= 4u && n <= 1024u && crc_words(w, n - 1u) == w[n - 1u]) return TWR_HELLO_SETTINGS_OLD_LAYOUT;
        return TWR_HELLO_SETTINGS_CORRUPT;
    }
    return crc_words(w, TWR_SETTINGS_WORDS - 1) == w[TWR_SETTINGS_WORDS - 1] ? TWR_HELLO_SETTINGS_LOADED
                                                                               : TWR_HELLO_SETTINGS_CORRUPT;
}

static void unpack(twr_device_t *d, const uint32_t *w)
{
    size_t i = 3;
    for (int k = 0; k < TWR_SETTING_COUNT; k++) {
        float v = w2f(w[i++]);
        d->setting[k] = twr_settings_check((uint8_t)k, v) == 0 ? v : TWR_SETTING_DEFAULT[k];
    }
    uint32_t flags = w[i++];
    d->keep_calibration = d->has_calibration = (uint8_t)(flags & 1u);
    d->keep_gains = d->has_gains = (uint8_t)((flags >> 8) & 1u);
    d->gains_controller = (uint8_t)(flags >> 16);
    d->controller = (uint8_t)(flags >> 24);
    for (int k = 0; k < TWR_CALIBRATION_VALUES; k++) d->calibration[k] = w2f(w[i++]);
    for (int k = 0; k < TWR_GAINS_VALUES; k++) d->gains[k] = w2f(w[i++]);
}

/* the slot holding the newest valid copy (-1: none), and what each holds */
static int newest(const twr_board_t *b, uint8_t found[2], uint32_t *seq)
{
    int best = -1;
    for (int s = 0; s < 2; s++) {
        const uint32_t *w = b->flash_area(b->ctx, s);
        found[s] = judge(w);
        if (found[s] == TWR_HELLO_SETTINGS_LOADED && (best < 0 || (int32_t)(w[2] - *seq) > 0)) {
            best = s;
            *seq = w[2];
        }
    }
    return best;
}

uint8_t twr_settings_load(const twr_board_t *b, twr_device_t *d)
{
    uint8_t found[2];
    uint32_t seq = 0;
    twr_settings_defaults(d);
    d->settings_seq = 0;
    if (!b->flash_area || !b->flash_area(b->ctx, 0) || !b->flash_area(b->ctx, 1)) return TWR_HELLO_SETTINGS_NO_FLASH;
    int s = newest(b, found, &seq);
    if (s >= 0) {
        unpack(d, b->flash_area(b->ctx, s));
        d->settings_seq = seq;
        return TWR_HELLO_SETTINGS_LOADED;
    }
    for (int k = 0; k < 2; k++)
        if (found[k] == TWR_HELLO_SETTINGS_CORRUPT) return TWR_HELLO_SETTINGS_CORRUPT;
    for (int k = 0; k < 2; k++)
        if (found[k] == TWR_HELLO_SETTINGS_OLD_LAYOUT) return TWR_HELLO_SETTINGS_OLD_LAYOUT;
    return TWR_HELLO_SETTINGS_EMPTY;
}

int twr_settings_save(const twr_board_t *b, twr_device_t *d)
{
    uint8_t found[2];
    uint32_t seq = 0, w[TWR_SETTINGS_WORDS];
    if (!b->flash_area || !b->flash_erase || !b->flash_program || !b->flash_area(b->ctx, 0)) return -1;
    int s = newest(b, found, &seq);
    int slot = s < 0 ? 0 : s ^ 1;  /* never over the newest copy */
    seq = s < 0 ? 1u : seq + 1u;
    pack(d, seq, w);
    if (!b->flash_erase(b->ctx, slot)) return 0;
    /* the header's magic last: a block cut short reads as no block (its CRC fails anyway) */
    for (uint32_t k = 1; k < TWR_SETTINGS_WORDS; k++)
        if (!b->flash_program(b->ctx, slot, k, w[k])) return 0;
    if (!b->flash_program(b->ctx, slot, 0, w[0])) return 0;
    const uint32_t *back = b->flash_area(b->ctx, slot);
    if (memcmp(back, w, sizeof w) != 0) return 0;
    d->settings_seq = seq;
    return 1;
}

void twr_rotate_counts(uint8_t rotation, const int16_t sensor[3], int16_t body[3])
{
    const int8_t *m = TWR_ROTATION[rotation < TWR_ROTATION_COUNT ? rotation : 0];
    int16_t in[3] = {sensor[0], sensor[1], sensor[2]};
    for (int k = 0; k < 3; k++) {
        int16_t v = in[(m[k] < 0 ? -m[k] : m[k]) - 1];
        body[k] = m[k] > 0 ? v : v == INT16_MIN ? INT16_MAX : (int16_t)-v;
    }
}
