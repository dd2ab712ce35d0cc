/* The firmware build's name: see twr_version.h.  The build passes -DTWR_FIRMWARE_VERSION. */
#include "twr_version.h"

const char *twr_firmware_version(void)
{
    return TWR_FIRMWARE_VERSION;
}
