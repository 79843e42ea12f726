/* src/codec/codec_internal.h — what codec.c lends the other files of src/codec (sweep.c), so
 * that a sweep document is scanned as strictly as a request, its numbers are written with the
 * same text, and its buffers grow by the same code. Not a public header: nothing outside
 * src/codec includes it.
 */
#ifndef MYO_CODEC_INTERNAL_H
#define MYO_CODEC_INTERNAL_H

#include <stdbool.h>
#include <stddef.h>

/** The strict RFC 8259 scan of codec.c (step 1 of its DESIGN): true when json (len bytes) is
 *  one well-formed JSON value; *values counts the values seen, *at is the byte offset reached
 *  (of the fault when false) and *why says what is wrong (when false). */
bool myo_codec_scan_(const char *json, size_t len, size_t *values, size_t *at, const char **why);

/** The shortest text that strtod() reads back as x (finite x), as in every encoded result;
 *  returns its length. */
int myo_codec_format_double_(char out[32], double x);

/** Grows *buf (capacity *cap, len bytes used) by doubling, from at least min_cap, until more
 *  bytes and a NUL fit; false (nothing changed) when that would overflow or realloc fails. */
bool myo_codec_reserve_(char **buf, size_t len, size_t *cap, size_t more, size_t min_cap);

#endif
