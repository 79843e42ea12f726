/* src/codec/number.h — what the codec's files share (not a public interface). */
#ifndef MYO_CODEC_NUMBER_H
#define MYO_CODEC_NUMBER_H

/** The shortest decimal text (C syntax, '.' whatever the locale) that strtod() reads back as
 *  the finite x, as the JSON encoder writes it; returns its length. */
int myo_codec_format_double(char out[32], double x);

#endif
