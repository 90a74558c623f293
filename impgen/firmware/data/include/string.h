/* string.h for impgen.firmware's freestanding builds: the memory functions, which zig's
 * compiler_rt provides on every target (the compiler may also call them on its own). */
#ifndef IMPGEN_FIRMWARE_STRING_H
#define IMPGEN_FIRMWARE_STRING_H

#include <stddef.h>

void *memcpy(void *restrict dest, const void *restrict src, size_t n);
void *memmove(void *dest, const void *src, size_t n);
void *memset(void *dest, int c, size_t n);
int memcmp(const void *a, const void *b, size_t n);

#endif
