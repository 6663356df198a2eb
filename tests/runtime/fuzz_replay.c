/* Replays corpus files through the fuzz target: each path given on the command line (CMake
 * globs tests/runtime/corpus/). A contract violation aborts; exit 0 means all replayed. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int main(int argc, char **argv) {
  static uint8_t buf[1 << 20];
  int i, n = 0;
  for (i = 1; i < argc; ++i) {
    FILE *f = fopen(argv[i], "rb");
    size_t len;
    if (!f) {
      printf("cannot open corpus file %s\n", argv[i]);
      return 2;
    }
    len = fread(buf, 1, sizeof buf, f);
    fclose(f);
    LLVMFuzzerTestOneInput(buf, len);
    ++n;
  }
  printf("replayed %d corpus files\n", n);
  if (n == 0) {
    printf("no corpus files given\n");
    return 1;
  }
  return 0;
}
