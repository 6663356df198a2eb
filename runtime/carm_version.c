/* carm_version / carm_version_string: the header's version, compiled into the library. */
#include "carm_internal.h"

unsigned long carm_version(void) { return CARM_VERSION_NUMBER; }

const char *carm_version_string(void) { return CARM_VERSION_STRING; }
