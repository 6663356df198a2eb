/* Corruption sweeps over one valid blob: every truncation, every single-bit flip, and every
 * flip with the CRC recomputed (so the validators, not the CRC, must decide). Bare-metal
 * builds flip every 7th bit only (CARM_SWEEP_BIT_STRIDE, set in CMakeLists.txt). */
#ifndef CARM_CORRUPT_SWEEP_H
#define CARM_CORRUPT_SWEEP_H

#include <stddef.h>
#include <stdint.h>

typedef struct sweep_result {
  long base_rejected;      /* 1 when the unmodified blob fails to load (must be 0) */
  long truncated_accepted; /* truncations that loaded (must be 0) */
  long flips_accepted;     /* single-bit flips that loaded (must be 0: the CRC catches them) */
  long recrc_accepted;     /* flips with a fixed CRC that loaded (allowed: e.g. a mantissa bit) */
  long recrc_bad;          /* ... of which an evaluation gave non-finite output, or a rejection
                              whose bad_offset lay outside the blob (must be 0) */
} sweep_result;

/* work must hold size bytes; blob is not modified. */
sweep_result corrupt_sweep(const uint8_t *blob, size_t size, uint8_t *work);

#endif
