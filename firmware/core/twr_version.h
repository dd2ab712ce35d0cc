/* The firmware build's name, as hello's firmware field carries it (12 characters at most):
 * "twr-" and the source's git commit, "+" when built from a changed tree. */
#ifndef TWR_VERSION_H
#define TWR_VERSION_H

const char *twr_firmware_version(void);

#endif
