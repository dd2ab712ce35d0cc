#include "twr_text.h"

#include "twr_link.h"

int twr_text_format_f32(float v, char *out)
{
    return twr_format_f32(v, out);
}

int twr_text_parse_f32(const char *s, size_t n, float *v)
{
    return twr_parse_f32(s, n, v);
}
