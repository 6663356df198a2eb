/* Fails on purpose. Registered with WILL_FAIL: it proves that a failing exit status gets
 * out of the emulator (semihosting SYS_EXIT with a non-zero code -> qemu exits non-zero),
 * so a passing target test means the program really passed. */
#include <stdio.h>

#include "carm/carm.h"

int main(void) {
  /* A real check that is false: the CRC of "123456789" is 0xCBF43926, not 0. */
  int ok = carm_crc32("123456789", 9) == 0u;
  printf("must_fail: deliberate failing check (crc32 == 0): %s\n", ok ? "passed" : "FAILED");
  printf("%d passed, %d failed\n", ok ? 1 : 0, ok ? 0 : 1);
  return ok ? 0 : 1;
}
