// The public header alone, as C++17 with -Werror -Wall -Wextra -pedantic.
#include "carm/carm.h"

int carm_header_cxx17_probe();
int carm_header_cxx17_probe() { return static_cast<int>(sizeof(carm_model)) + CARM_OK; }

// Both enums are 32 bits on every ABI, short enums included.
static_assert(sizeof(carm_status) == 4, "carm_status must be 4 bytes");
static_assert(sizeof(carm_model_kind) == 4, "carm_model_kind must be 4 bytes");
