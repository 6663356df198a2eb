/* The smallest end-to-end proof that a cross build of the runtime runs on its target:
 * names of statuses, the CRC check value, and carm_load refusing bad buffers. It uses only
 * printf, so it runs over semihosting. Last line: "N passed, N failed". */
#include <stdio.h>
#include <string.h>

#include "carm/carm.h"

static int n_passed, n_failed;

static void check(int ok, const char *what, int line) {
  if (ok) {
    ++n_passed;
  } else {
    ++n_failed;
    printf("FAIL line %d: %s\n", line, what);
  }
}
#define CHECK(cond) check((cond) != 0, #cond, __LINE__)

/* The header of a 1.0 blob with file_size = 32, section_count = 1, and a CRC over it. */
static size_t make_header_only(unsigned char *b) {
  static const unsigned char magic[8] = {0x89, 'C', 'A', 'R', 'M', 0x0D, 0x0A, 0x1A};
  uint32_t crc;
  memset(b, 0, 32);
  memcpy(b, magic, 8);
  b[8] = 1;   /* version_major, little-endian */
  b[12] = 32; /* file_size */
  b[16] = 1;  /* section_count */
  crc = carm_crc32(b, 28);
  b[28] = (unsigned char)(crc & 0xFFu);
  b[29] = (unsigned char)((crc >> 8) & 0xFFu);
  b[30] = (unsigned char)((crc >> 16) & 0xFFu);
  b[31] = (unsigned char)((crc >> 24) & 0xFFu);
  return 32;
}

int main(void) {
  static carm_model model; /* static: 19.2 KiB (double) is large for a small stack */
  unsigned char blob[64];
  size_t bad = 12345;
  carm_pose pose;
  carm_status st;
  const uint32_t one = 1;

  printf("target_smoke: %s-endian, sizeof(carm_real) = %u, sizeof(carm_model) = %u, "
         "sizeof(carm_status) = %u\n",
         *(const unsigned char *)&one ? "little" : "big", (unsigned)sizeof(carm_real),
         (unsigned)sizeof(carm_model), (unsigned)sizeof(carm_status));

  CHECK(strcmp(carm_status_name(CARM_OK), "ok") == 0);
  CHECK(strcmp(carm_status_name(CARM_ERR_CRC), "crc") == 0);
  /* 200, not 9999: arm-none-eabi uses short enums (AAPCS), so carm_status may be one byte
   * there and a larger number would not survive the conversion. */
  CHECK(strcmp(carm_status_name((carm_status)200), "unknown") == 0);
  CHECK(carm_crc32("123456789", 9) == 0xCBF43926u);
  /* the library linked is the header's version (its own _f32 names in the float build) */
  CHECK(carm_version() == CARM_VERSION_NUMBER);
  CHECK(strcmp(carm_version_string(), CARM_VERSION_STRING) == 0);

  /* Too short, then wrong magic. */
  memset(blob, 0, sizeof blob);
  CHECK(carm_load(&model, blob, 8, &bad) == CARM_ERR_TRUNCATED);
  CHECK(carm_load(&model, blob, sizeof blob, &bad) == CARM_ERR_BAD_MAGIC);
  CHECK(bad == 0);

  /* A well-formed header whose one section cannot fit: the framing is wrong. A reader that
   * got the byte order wrong would see file_size != 32 or a CRC error instead. */
  make_header_only(blob);
  st = carm_load(&model, blob, 32, &bad);
  printf("target_smoke: header-only blob -> %s at offset %u\n", carm_status_name(st),
         (unsigned)bad);
  CHECK(st == CARM_ERR_FRAMING || st == CARM_ERR_TRUNCATED);

  /* One flipped bit: the CRC must catch it. */
  make_header_only(blob);
  blob[20] ^= 0x01;
  CHECK(carm_load(&model, blob, 32, &bad) == CARM_ERR_CRC);
  CHECK(bad == 28);

  /* A model whose load failed refuses to evaluate. */
  CHECK(carm_eval(&model, 0, 0, 1000, &pose) == CARM_ERR_NOT_LOADED);

  printf("%d passed, %d failed\n", n_passed, n_failed);
  return n_failed == 0 ? 0 : 1;
}
