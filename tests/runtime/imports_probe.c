/* A library that imports malloc and printf: check_imports.cmake must reject it (the
 * must-fail test that proves the import check can fail). */
#include <stdio.h>
#include <stdlib.h>

void *carm_imports_probe(size_t n);
void *carm_imports_probe(size_t n) {
  printf("%lu\n", (unsigned long)n);
  return malloc(n);
}
