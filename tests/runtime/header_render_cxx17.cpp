// The renderer and batch headers alone (each pulls in carm.h), as C++17 with -Werror.
#include "carm/carm_render.h"
#include "carm/carm_batch.h"

int carm_header_render_cxx17_probe();
int carm_header_render_cxx17_probe() { return static_cast<int>(sizeof(carm_batch_out)) + CARM_OK; }
