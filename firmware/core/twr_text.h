/* The text dialect's numbers (twr_link.h), callable from outside the header: the Python
 * binding tests them against Python's own spelling. */
#ifndef TWR_TEXT_H
#define TWR_TEXT_H

#include <stddef.h>

/* v as Python's format(v, ".9g"), into out (at least 16 bytes); returns the length */
int twr_text_format_f32(float v, char *out);
/* the float Python's float() then struct "<f" read from s (n bytes): 1, or 0 when none */
int twr_text_parse_f32(const char *s, size_t n, float *v);

#endif
