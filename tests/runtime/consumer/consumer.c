/* Links the runtime as a user's program does and checks that what it links is what the
 * header says: the version, and a model that refuses an empty blob by the documented
 * status. Prints one line; exit 0 when both hold. */
#include <stdio.h>
#include <string.h>

#include "carm/carm.h"

int main(void) {
  static carm_model model; /* large: keep it off the stack */
  const unsigned char nothing[1] = {0};
  const carm_status s = carm_load(&model, nothing, 0, NULL);
  const int version_ok = carm_version() == CARM_VERSION_NUMBER &&
                         strcmp(carm_version_string(), CARM_VERSION_STRING) == 0;
  printf("consumer: carm %s, empty blob -> %s\n", carm_version_string(), carm_status_name(s));
  return version_ok && s != CARM_OK ? 0 : 1;
}
