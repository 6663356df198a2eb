/* The renderer and batch headers alone (each pulls in carm.h), as ISO C99 with -Werror. */
#include "carm/carm_batch.h"
#include "carm/carm_render.h"

int carm_header_render_c99_probe(void);
int carm_header_render_c99_probe(void) { return (int)sizeof(carm_batch_out) + CARM_OK; }
