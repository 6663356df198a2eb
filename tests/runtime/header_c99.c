/* The public header alone, as ISO C99 with -Werror -Wall -Wextra -pedantic. */
#include "carm/carm.h"

int carm_header_c99_probe(void);
int carm_header_c99_probe(void) { return (int)sizeof(carm_model) + CARM_OK; }

/* Both enums are 32 bits on every ABI, short enums included (compile-time: a negative array
 * size is an error). */
typedef char carm_header_status_is_32bit[sizeof(carm_status) == 4 ? 1 : -1];
typedef char carm_header_kind_is_32bit[sizeof(carm_model_kind) == 4 ? 1 : -1];
