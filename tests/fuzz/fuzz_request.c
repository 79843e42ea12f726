/* tests/fuzz/fuzz_request.c — libFuzzer target: the request decoder and its round trip.
 *
 * Any input must decode to MYO_OK or to a listed error, never crash. A valid request, encoded
 * back to canonical JSON, must decode again to the very same struct (memcmp: the decoder
 * zeroes padding and unused slots) and encode to the very same text. The same input read as
 * a result document by the exporter (CSV, .sto, the schedules) must render or be refused as
 * MYO_E_PARSE.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "myoshare/codec.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void die(const char *what, const char *text)
{
    fprintf(stderr, "fuzz_request: %s\n%s\n", what, text != NULL ? text : "");
    abort();
}

static void export_both(const uint8_t *data, size_t size)
{
    for (int f = 0; f < 3; f++) {
        struct myo_error err;
        size_t n = 0;
        char *t =
            myo_codec_export_result((const char *)data, size, (enum myo_export_format)f, &n, &err);
        if (t == NULL && err.code != MYO_E_PARSE && err.code != MYO_E_NOMEM)
            die("an export fails with MYO_E_PARSE", err.message);
        if (t != NULL && strlen(t) != n)
            die("an export's length is its text's", NULL);
        free(t);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static struct myo_problem a, b;
    export_both(data, size);
    struct myo_error_list errors;
    enum myo_status st = myo_codec_decode_request((const char *)data, size, NULL, &a, &errors);
    if (st != MYO_OK) {
        if (errors.count < 1 || errors.items[0].code != st || st < 0)
            die("a failed decode must list its first error", NULL);
        for (int i = 0; i < errors.count; i++)
            if (memchr(errors.items[i].pointer, '\0', sizeof errors.items[i].pointer) == NULL)
                die("unterminated pointer", NULL);
        char *doc = myo_codec_encode_problem(422, "Unprocessable Content", NULL, &errors);
        if (doc == NULL)
            die("the problem document must encode", NULL);
        free(doc);
        return 0;
    }
    struct myo_error err;
    char *text = myo_codec_encode_request(&a, &err);
    if (text == NULL)
        die("a valid request must encode", err.message);
    st = myo_codec_decode_request(text, strlen(text), NULL, &b, &errors);
    if (st != MYO_OK)
        die("the canonical form must decode", text);
    if (memcmp(&a, &b, sizeof a) != 0)
        die("decode(encode(p)) != p", text);
    char *again = myo_codec_encode_request(&b, &err);
    if (again == NULL || strcmp(text, again) != 0)
        die("encode is not a fixed point", text);
    free(again);
    free(text);
    return 0;
}
