# The C99 runtime (libm only).
