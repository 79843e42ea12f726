/* tests/unit/test_codec.c — the JSON codec: strict decoding with pointers, exact round trips,
 * result encoding (parsed back with cJSON), problem documents, presets. */
#include <cjson/cJSON.h>
#include <float.h>
#include <locale.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "check.h"
#include "myoshare/codec.h"

#define PRESET_HEAD "{\"preset\":\"elbow-flexors\",\"objective\":{\"kind\":\"fatigue\"},"
#define MINIMAL PRESET_HEAD "\"horizon_s\":20}"
#define ONE_MUSCLE(fields)                                                                         \
    "{\"muscles\":[{\"name\":\"BIC\",\"f0max_n\":849.29,\"moment_arm_m\":0.0483" fields "}],"      \
    "\"load\":{\"weight_n\":20,\"com_distance_m\":0.279},\"objective\":{\"kind\":\"activation\"}," \
    "\"horizon_s\":5}"

static struct myo_problem problem_buf, problem_buf2;

static void dump(const struct myo_error_list *l)
{
    for (int i = 0; i < l->count; i++)
        fprintf(stderr, "    [%d] %s '%s': %s\n", i, myo_status_str(l->items[i].code),
                l->items[i].pointer, l->items[i].message);
}

/* Decodes len bytes from an exact-size heap copy (ASan sees any over-read). */
static enum myo_status decode_n(const char *json, size_t len, const struct myo_limits *lim,
                                struct myo_problem *p, struct myo_error_list *l)
{
    char *copy = malloc(len > 0 ? len : 1);
    memcpy(copy, json, len);
    enum myo_status st = myo_codec_decode_request(copy, len, lim, p, l);
    free(copy);
    return st;
}

static enum myo_status decode(const char *json, struct myo_problem *p, struct myo_error_list *l)
{
    return decode_n(json, strlen(json), NULL, p, l);
}

static int has(const struct myo_error_list *l, const char *pointer, enum myo_status code)
{
    for (int i = 0; i < l->count; i++)
        if (strcmp(l->items[i].pointer, pointer) == 0 && l->items[i].code == code)
            return 1;
    return 0;
}

/* The decode fails with status code, lists an error at pointer with that code, and leaves the
 * caller's problem untouched. msg, if not NULL, must appear in that error's message. */
static void expect_n(const char *json, size_t len, const struct myo_limits *lim,
                     enum myo_status code, const char *pointer, const char *msg, int line)
{
    struct myo_error_list l;
    memset(&problem_buf, 0xA5, sizeof problem_buf);
    enum myo_status st = decode_n(json, len, lim, &problem_buf, &l);
    int ok = st == code && has(&l, pointer, code);
    if (ok && msg != NULL) {
        ok = 0;
        for (int i = 0; i < l.count; i++)
            if (strcmp(l.items[i].pointer, pointer) == 0 && strstr(l.items[i].message, msg))
                ok = 1;
    }
    for (size_t i = 0; i < sizeof problem_buf; i++)
        if (((unsigned char *)&problem_buf)[i] != 0xA5)
            ok = 0;
    if (!ok) {
        fprintf(stderr, "line %d: expected %s at '%s'%s%s, got %s:\n", line, myo_status_str(code),
                pointer, msg ? " with " : "", msg ? msg : "", myo_status_str(st));
        dump(&l);
        check_failures++;
    }
}

#define EXPECT(json, code, pointer)                                                                \
    expect_n(json, strlen(json), NULL, code, pointer, NULL, __LINE__)
#define EXPECT_MSG(json, code, pointer, msg)                                                       \
    expect_n(json, strlen(json), NULL, code, pointer, msg, __LINE__)
#define INVALID(json, pointer) EXPECT(json, MYO_E_INVALID, pointer)
#define PARSE(json) EXPECT_MSG(json, MYO_E_PARSE, "", "byte offset")

static void expect_ok(const char *json, struct myo_problem *p, int line)
{
    struct myo_error_list l;
    if (decode(json, p, &l) != MYO_OK) {
        fprintf(stderr, "line %d: expected valid:\n", line);
        dump(&l);
        check_failures++;
    }
}
#define OK(json, p) expect_ok(json, p, __LINE__)

static void test_decode_valid(void)
{
    struct myo_problem *p = &problem_buf, ref;
    OK(MINIMAL, p);
    myo_problem_default(&ref);
    myo_preset_apply(myo_preset_find("elbow-flexors"), &ref);
    ref.objective.kind = MYO_OBJECTIVE_FATIGUE;
    ref.horizon_s = 20;
    CHECK(memcmp(p, &ref, sizeof ref) == 0);

    OK("{\"muscles\":[{\"name\":\"X.y-z_1\",\"f0max_n\":1e5,\"moment_arm_m\":1,"
       "\"fibre_length_norm\":0.4,\"fibre_velocity_norm\":1,"
       "\"fatigue\":{\"kf\":10,\"kr\":0,\"ld\":1000,\"lr\":1000},"
       "\"recruitment\":{\"order\":\"reverse\",\"a\":-0.2,\"b\":0.5},\"max_excitation\":0},"
       "{\"name\":\"B\",\"f0max_n\":1,\"moment_arm_m\":0.01}],"
       "\"load\":{\"weight_n\":1e5,\"com_distance_m\":2,\"inertia_kgm2\":100,"
       "\"elbow_angle_deg\":179.5},"
       "\"objective\":{\"kind\":\"static_activation\",\"exponent\":2,\"regularization\":0},"
       "\"horizon_s\":3600,\"discretization\":{\"method\":\"collocation\",\"intervals\":20000},"
       "\"initial_state\":{\"kind\":\"rest\",\"ramp_s\":3599.5},"
       "\"output\":{\"sample_interval_s\":0.036}," /* 2 x 100001 values */
       "\"solver\":{\"tolerance\":1e-12,\"max_iterations\":100000,\"time_limit_s\":600,"
       "\"moment_band\":0.0001,\"linear_solver\":\"mumps\"}}",
       p);
    CHECK(p->n_muscles == 2 && strcmp(p->muscles[0].name, "X.y-z_1") == 0);
    CHECK(p->muscles[0].f0max_n == 1e5 && p->muscles[0].moment_arm_m == 1.0);
    CHECK(p->muscles[0].fibre_length == 0.4 && p->muscles[0].fibre_velocity == 1.0);
    CHECK(p->muscles[0].fatigue.kf == 10 && p->muscles[0].fatigue.kr == 0);
    CHECK(p->muscles[0].fatigue.ld == 1000 && p->muscles[0].fatigue.lr == 1000);
    CHECK(p->muscles[0].recruitment.order == MYO_RECRUIT_REVERSE);
    CHECK(p->muscles[0].recruitment.a == -0.2 && p->muscles[0].recruitment.b == 0.5);
    CHECK(p->muscles[0].max_excitation == 0.0);
    /* omitted muscle fields take their defaults */
    CHECK(p->muscles[1].max_excitation == 1.0);
    CHECK(p->muscles[1].fatigue.kf == 0.016 && p->muscles[1].fatigue.lr == 60);
    CHECK(p->muscles[1].recruitment.order == MYO_RECRUIT_NORMAL);
    CHECK(p->muscles[1].fibre_length == 1.0 && p->muscles[1].fibre_velocity == 0.0);
    CHECK(p->load.weight_n == 1e5 && p->load.com_distance_m == 2);
    CHECK(p->load.inertia_kgm2 == 100 && p->load.elbow_angle_deg == 179.5);
    CHECK(p->objective.kind == MYO_OBJECTIVE_STATIC && p->objective.exponent == 2);
    CHECK(p->objective.regularization == 0);
    CHECK(p->horizon_s == 3600 && p->discretization.intervals == 20000);
    CHECK(p->initial_state.kind == MYO_INITIAL_REST && p->initial_state.ramp_s == 3599.5);
    CHECK(p->output.sample_interval_s == 0.036);
    CHECK(p->solver.tolerance == 1e-12 && p->solver.max_iterations == 100000);
    CHECK(p->solver.time_limit_s == 600 && p->solver.moment_band == 1e-4);
    CHECK(p->solver.linear_solver == MYO_LINEAR_MUMPS);

    /* load with a preset: optional, and the fields given override the preset's */
    OK(PRESET_HEAD "\"horizon_s\":20,\"load\":{\"weight_n\":60}}", p);
    CHECK(p->load.weight_n == 60 && p->load.com_distance_m == 0.279);
    CHECK(p->n_muscles == 3);
    /* fourier fields */
    OK(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"method\":\"fourier\",\"order\":7,"
                   "\"omega0_rad_s\":0.25,\"intervals\":100}}",
       p);
    CHECK(p->discretization.method == MYO_METHOD_FOURIER && p->discretization.order == 7);
    CHECK(p->discretization.omega0_rad_s == 0.25 && p->discretization.intervals == 100);
    /* integer-valued numbers in any JSON spelling are integers */
    OK("{\"preset\":\"elbow-flexors\",\"horizon_s\":20,\"discretization\":{\"intervals\":3e2},"
       "\"objective\":{\"kind\":\"fatigue\",\"exponent\":2.0}}",
       p);
    CHECK(p->discretization.intervals == 300 && p->objective.exponent == 2);
    /* escapes in strings, a BOM, whitespace everywhere, no NUL terminator (decode_n) */
    OK("\xEF\xBB\xBF {\n\t\"muscles\" : [ {\"name\":\"\\u0042I\\u0043\",\"f0max_n\":849.29,"
       "\"moment_arm_m\":0.0483} ] ,\"load\":{\"weight_n\":20,\"com_distance_m\":0.279},"
       "\"objective\":{\"kind\":\"activation\"},\"horizon_s\":5 } \r\n",
       p);
    CHECK(strcmp(p->muscles[0].name, "BIC") == 0);
    /* -0 is a valid omega0 (>= 0) */
    OK(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"method\":\"fourier\","
                   "\"omega0_rad_s\":-0}}",
       p);
    CHECK(p->discretization.omega0_rad_s == 0.0);
    /* 31 characters is the longest name */
    OK("{\"muscles\":[{\"name\":\"ABCDEFGHIJABCDEFGHIJABCDEFGHIJA\",\"f0max_n\":800,"
       "\"moment_arm_m\":0.05}],\"load\":{\"weight_n\":20,\"com_distance_m\":0.279},"
       "\"objective\":{\"kind\":\"activation\"},\"horizon_s\":5}",
       p);
    /* a load no muscle can lift is the solver's answer, not a validation error */
    OK(PRESET_HEAD "\"horizon_s\":20,\"load\":{\"weight_n\":90000}}", p);
    /* NULL error list */
    CHECK(myo_codec_decode_request(MINIMAL, strlen(MINIMAL), NULL, p, NULL) == MYO_OK);
    CHECK(myo_codec_decode_request("{", 1, NULL, p, NULL) == MYO_E_PARSE);
}

static void test_parse_errors(void)
{
    PARSE("");
    PARSE("   ");
    PARSE("{");
    PARSE("{\"preset\":");
    PARSE("{\"preset\":\"elbow-flexors\"");
    PARSE("{\"a\":}");
    PARSE("{\"a\" 1}");
    PARSE("{a:1}");
    PARSE("{'a':1}");
    PARSE("[1,]");
    PARSE("{\"a\":1,}");
    PARSE("{} x");
    PARSE("{}{}");
    PARSE("\x01{}");
    PARSE("nul");
    PARSE("tru");
    PARSE("NaN");
    PARSE("Infinity");
    PARSE(PRESET_HEAD "\"horizon_s\":-}");
    PARSE(PRESET_HEAD "\"horizon_s\":020}");
    PARSE(PRESET_HEAD "\"horizon_s\":20.}");
    PARSE(PRESET_HEAD "\"horizon_s\":.5}");
    PARSE(PRESET_HEAD "\"horizon_s\":+20}");
    PARSE(PRESET_HEAD "\"horizon_s\":1e}");
    PARSE(PRESET_HEAD "\"horizon_s\":1e+}");
    PARSE(PRESET_HEAD "\"horizon_s\":0x14}");
    /* strings: escapes, control characters, UTF-8 */
    PARSE("{\"preset\":\"a\\x\"}");
    PARSE("{\"preset\":\"a\\u12\"}");
    PARSE("{\"preset\":\"a\\u12G4\"}");
    PARSE("{\"preset\":\"tab\there\"}");
    PARSE("{\"preset\":\"\\ud83d\"}");
    PARSE("{\"preset\":\"\\ud83d\\u0041\"}");
    PARSE("{\"preset\":\"\\ude00\"}");
    PARSE("{\"preset\":\"\xff\"}");
    PARSE("{\"preset\":\"\xc0\xaf\"}");         /* overlong '/' */
    PARSE("{\"preset\":\"\xed\xa0\x80\"}");     /* UTF-8 encoded surrogate */
    PARSE("{\"preset\":\"\xf4\x90\x80\x80\"}"); /* above U+10FFFF */
    PARSE("{\"preset\":\"\xe2\x82\"}");         /* truncated sequence */
}

static void test_parse_errors_binary(void)
{
    /* a NUL byte inside a string, and after the document */
    static const char nul_in[] = "{\"preset\":\"elbow\0-flexors\"}";
    expect_n(nul_in, sizeof nul_in - 1, NULL, MYO_E_PARSE, "", "byte offset", __LINE__);
    static const char nul_after[] = MINIMAL "\0junk";
    expect_n(nul_after, sizeof nul_after - 1, NULL, MYO_E_PARSE, "", "after the JSON value",
             __LINE__);
    PARSE("{\"muscles\":[{\"name\":\"BIC\\u0000X\",\"f0max_n\":849.29,\"moment_arm_m\":0.0483}],"
          "\"load\":{\"weight_n\":20,\"com_distance_m\":0.279},\"objective\":{\"kind\":"
          "\"activation\"},\"horizon_s\":5}");
    /* the offset points at the fault */
    struct myo_error_list l;
    decode("{\"a\": tru}", &problem_buf, &l);
    CHECK(l.count == 1 && strstr(l.items[0].message, "byte offset 6") != NULL);
    /* the text stops at len, whatever follows in memory */
    CHECK(myo_codec_decode_request(MINIMAL, strlen(MINIMAL) - 1, NULL, &problem_buf, &l) ==
          MYO_E_PARSE);
    CHECK(myo_codec_decode_request(NULL, 0, NULL, &problem_buf, &l) == MYO_E_PARSE);
}

static char *repeat(const char *head, const char *unit, size_t n, const char *tail)
{
    size_t hl = strlen(head), ul = strlen(unit), tl = strlen(tail);
    char *s = malloc(hl + ul * n + tl + 1);
    memcpy(s, head, hl);
    for (size_t i = 0; i < n; i++)
        memcpy(s + hl + i * ul, unit, ul);
    memcpy(s + hl + ul * n, tail, tl + 1);
    return s;
}

static void test_hostile(void)
{
    /* deep nesting: an error, not a stack overflow (cJSON alone would go 1000 deep) */
    char *s = repeat("", "[", 200000, "");
    EXPECT_MSG(s, MYO_E_PARSE, "", "nested deeper");
    free(s);
    s = repeat("", "{\"a\":", 100000, "");
    EXPECT_MSG(s, MYO_E_PARSE, "", "nested deeper");
    free(s);
    char *inner = repeat(PRESET_HEAD "\"horizon_s\":", "[", 70, "");
    s = repeat(inner, "]", 70, "}");
    EXPECT_MSG(s, MYO_E_PARSE, "", "nested deeper");
    free(s);
    free(inner);
    inner = repeat(PRESET_HEAD "\"horizon_s\":", "[", 10, "");
    s = repeat(inner, "]", 10, "}");
    EXPECT_MSG(s, MYO_E_INVALID, "/horizon_s", "expected a number, got an array");
    free(s);
    free(inner);
    /* a 10 MB number: rejected (a decoder that went quadratic here would hit meson's test
     * timeout; the suite asserts no timings) */
    s = repeat(PRESET_HEAD "\"horizon_s\":", "1", 10u << 20, "}");
    EXPECT_MSG(s, MYO_E_PARSE, "", "longer than 63");
    free(s);
    s = repeat(PRESET_HEAD "\"horizon_s\":20.", "0", 70, "}");
    EXPECT_MSG(s, MYO_E_PARSE, "", "longer than 63");
    free(s);
    /* a 10 MB string value: decoded, rejected as a field */
    s = repeat(PRESET_HEAD "\"horizon_s\":20,\"preset\":\"", "x", 10u << 20, "\"}");
    EXPECT(s, MYO_E_INVALID, "/preset");
    free(s);
    /* 100000 muscles: a limit error, not 100000 error messages; refused by the count of
     * values before any tree is built (issue #18) */
    s = repeat("{\"muscles\":[", "{},", 100000,
               "{}],\"load\":{\"weight_n\":20,\"com_distance_m\":0.279},"
               "\"objective\":{\"kind\":\"activation\"},\"horizon_s\":5}");
    EXPECT_MSG(s, MYO_E_LIMIT, "", "JSON values");
    free(s);
    /* 1000 muscles: under the count of values, refused by the muscle limit */
    s = repeat("{\"muscles\":[", "{},", 1000,
               "{}],\"load\":{\"weight_n\":20,\"com_distance_m\":0.279},"
               "\"objective\":{\"kind\":\"activation\"},\"horizon_s\":5}");
    EXPECT(s, MYO_E_LIMIT, "/muscles");
    free(s);
    /* 1 MiB of [0,0,...] (issue #18: 28 times its size in cJSON nodes) */
    s = repeat("[", "0,", 524286, "0]");
    EXPECT_MSG(s, MYO_E_LIMIT, "", "JSON values");
    free(s);
    s = repeat("[", "0,", MYO_CODEC_VALUES_MAX - 2, "0]"); /* the array and its values */
    EXPECT_MSG(s, MYO_E_INVALID, "", "");
    free(s);
    s = repeat("[", "0,", MYO_CODEC_VALUES_MAX - 1, "0]");
    EXPECT_MSG(s, MYO_E_LIMIT, "", "JSON values");
    free(s);
    /* many unknown keys: the error list truncates */
    s = repeat("{", "\"k\":1,", 100, "\"horizon_s\":1}");
    struct myo_error_list l;
    CHECK(decode(s, &problem_buf, &l) == MYO_E_INVALID);
    CHECK(l.count == MYO_ERROR_LIST_MAX && l.truncated);
    char *doc = myo_codec_encode_problem(422, "Unprocessable Content", NULL, &l);
    CHECK(doc != NULL && strstr(doc, "\"errors_truncated\":true") != NULL);
    free(doc);
    free(s);
}

static void test_structure_errors(void)
{
    INVALID("[]", "");
    INVALID("3", "");
    INVALID("\"request\"", "");
    INVALID("null", "");
    INVALID("{}", "/muscles");
    INVALID("{}", "/load");
    INVALID("{}", "/objective");
    INVALID("{}", "/horizon_s");
    EXPECT_MSG(PRESET_HEAD "\"Horizon_s\":20}", MYO_E_INVALID, "/Horizon_s", "allowed keys");
}

static void test_field_errors(void)
{
    /* required members */
    EXPECT_MSG(PRESET_HEAD "\"solver\":{}}", MYO_E_INVALID, "/horizon_s", "is required");
    EXPECT_MSG("{\"preset\":\"elbow-flexors\",\"horizon_s\":20}", MYO_E_INVALID, "/objective",
               "is required");
    INVALID("{\"preset\":\"elbow-flexors\",\"horizon_s\":20,\"objective\":{}}", "/objective/kind");
    EXPECT_MSG("{\"muscles\":[{\"f0max_n\":1,\"moment_arm_m\":0.1}],\"load\":{\"weight_n\":20,"
               "\"com_distance_m\":0.279},\"objective\":{\"kind\":\"activation\"},"
               "\"horizon_s\":5}",
               MYO_E_INVALID, "/muscles/0/name", "is required");
    INVALID("{\"muscles\":[{\"name\":\"A\",\"moment_arm_m\":0.1}],\"load\":{\"weight_n\":20,"
            "\"com_distance_m\":0.279},\"objective\":{\"kind\":\"activation\"},\"horizon_s\":5}",
            "/muscles/0/f0max_n");
    INVALID("{\"muscles\":[{\"name\":\"A\",\"f0max_n\":1}],\"load\":{\"weight_n\":20,"
            "\"com_distance_m\":0.279},\"objective\":{\"kind\":\"activation\"},\"horizon_s\":5}",
            "/muscles/0/moment_arm_m");
    INVALID("{\"muscles\":[{\"name\":\"A\",\"f0max_n\":1,\"moment_arm_m\":0.1}],\"load\":{},"
            "\"objective\":{\"kind\":\"activation\"},\"horizon_s\":5}",
            "/load/weight_n");
    INVALID("{\"muscles\":[{\"name\":\"A\",\"f0max_n\":1,\"moment_arm_m\":0.1}],\"load\":{},"
            "\"objective\":{\"kind\":\"activation\"},\"horizon_s\":5}",
            "/load/com_distance_m");
    INVALID("{\"muscles\":[{\"name\":\"A\",\"f0max_n\":1,\"moment_arm_m\":0.1}],"
            "\"objective\":{\"kind\":\"activation\"},\"horizon_s\":5}",
            "/load");

    /* muscles or preset */
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"muscles\":[]}", "/preset");
    EXPECT_MSG("{\"preset\":\"knee\",\"objective\":{\"kind\":\"fatigue\"},\"horizon_s\":20}",
               MYO_E_INVALID, "/preset", "elbow-flexors");
    INVALID("{\"preset\":7,\"objective\":{\"kind\":\"fatigue\"},\"horizon_s\":20}", "/preset");
    {
        /* an unknown preset is one error, not also "no muscles" */
        struct myo_error_list l;
        decode("{\"preset\":\"knee\",\"objective\":{\"kind\":\"fatigue\"},\"horizon_s\":20}",
               &problem_buf, &l);
        CHECK(l.count == 1);
    }
    INVALID("{\"muscles\":[],\"load\":{\"weight_n\":20,\"com_distance_m\":0.279},"
            "\"objective\":{\"kind\":\"activation\"},\"horizon_s\":5}",
            "/muscles");
    INVALID("{\"muscles\":{},\"load\":{\"weight_n\":20,\"com_distance_m\":0.279},"
            "\"objective\":{\"kind\":\"activation\"},\"horizon_s\":5}",
            "/muscles");
    INVALID("{\"muscles\":[3],\"load\":{\"weight_n\":20,\"com_distance_m\":0.279},"
            "\"objective\":{\"kind\":\"activation\"},\"horizon_s\":5}",
            "/muscles/0");

    /* wrong types */
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":\"20\"}", MYO_E_INVALID, "/horizon_s",
               "expected a number, got a string");
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":true}", MYO_E_INVALID, "/horizon_s",
               "expected a number, got a boolean");
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":null}", MYO_E_INVALID, "/horizon_s",
               "expected a number, got null");
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":20,\"solver\":[]}", MYO_E_INVALID, "/solver",
               "expected an object");
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"intervals\":\"300\"}}",
               MYO_E_INVALID, "/discretization/intervals", "expected an integer");
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"method\":1}}", MYO_E_INVALID,
               "/discretization/method", "expected a string");
    EXPECT_MSG(ONE_MUSCLE(",\"fatigue\":[]"), MYO_E_INVALID, "/muscles/0/fatigue",
               "expected an object");
    EXPECT_MSG(ONE_MUSCLE(",\"recruitment\":\"normal\""), MYO_E_INVALID, "/muscles/0/recruitment",
               "expected an object");
    EXPECT_MSG(ONE_MUSCLE(",\"fatigue\":{\"kf\":\"fast\"}"), MYO_E_INVALID, "/muscles/0/fatigue/kf",
               "expected a number");
    EXPECT_MSG(ONE_MUSCLE(",\"max_excitation\":\"half\""), MYO_E_INVALID,
               "/muscles/0/max_excitation", "expected a number");
    EXPECT_MSG("{\"muscles\":[{\"name\":5,\"f0max_n\":1,\"moment_arm_m\":0.1}],\"load\":{"
               "\"weight_n\":20,\"com_distance_m\":0.279},\"objective\":{\"kind\":"
               "\"activation\"},\"horizon_s\":5}",
               MYO_E_INVALID, "/muscles/0/name", "expected a string");
    {
        /* a wrongly typed field is reported once, not also as out of range */
        struct myo_error_list l;
        decode(PRESET_HEAD "\"horizon_s\":\"20\"}", &problem_buf, &l);
        CHECK(l.count == 1);
        decode(ONE_MUSCLE(",\"f0max_n\":\"x\""), &problem_buf, &l);
        CHECK(l.count == 1 && strcmp(l.items[0].pointer, "/muscles/0/f0max_n") == 0);
    }

    /* numbers */
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":1e999}", MYO_E_INVALID, "/horizon_s", "finite");
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":-1e999}", MYO_E_INVALID, "/horizon_s", "finite");
    INVALID(PRESET_HEAD "\"horizon_s\":-0}", "/horizon_s");
    INVALID(PRESET_HEAD "\"horizon_s\":1e-999}", "/horizon_s");   /* underflows to 0 */
    INVALID(PRESET_HEAD "\"horizon_s\":4.9e-324}", "/horizon_s"); /* issue #18: subnormal */
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"method\":\"fourier\","
                        "\"omega0_rad_s\":1e308}}",
            "/discretization/omega0_rad_s");
    EXPECT(PRESET_HEAD "\"horizon_s\":1e308}", MYO_E_LIMIT, "/horizon_s");
    EXPECT(PRESET_HEAD "\"horizon_s\":3600.5}", MYO_E_LIMIT, "/horizon_s");
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"intervals\":300.5}}",
               MYO_E_INVALID, "/discretization/intervals", "expected an integer, got 300.5");
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"intervals\":1e10}}",
               MYO_E_INVALID, "/discretization/intervals", "[-2147483648, 2147483647]");
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"intervals\":"
                           "123456789012345678901234567890}}",
               MYO_E_INVALID, "/discretization/intervals", "expected an integer in");
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"intervals\":-2147483649}}",
            "/discretization/intervals");
    EXPECT(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"intervals\":2147483647}}",
           MYO_E_LIMIT, "/discretization/intervals");
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"intervals\":1e999}}",
               MYO_E_INVALID, "/discretization/intervals", "overflows");
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"solver\":{\"max_iterations\":0.5}}",
            "/solver/max_iterations");

    /* enums */
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"method\":\"Fourier\"}}",
               MYO_E_INVALID, "/discretization/method", "\"collocation\", \"fourier\"");
    INVALID("{\"preset\":\"elbow-flexors\",\"objective\":{\"kind\":\"longest\"},"
            "\"horizon_s\":20}",
            "/objective/kind");
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"initial_state\":{\"kind\":\"resting\"}}",
            "/initial_state/kind");
    INVALID(ONE_MUSCLE(",\"recruitment\":{\"order\":\"inverse\"}"), "/muscles/0/recruitment/order");

    /* fields allowed only with some options */
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"order\":5}}", MYO_E_INVALID,
               "/discretization/order", "only allowed with method \"fourier\"");
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"method\":\"collocation\","
                        "\"omega0_rad_s\":1}}",
            "/discretization/omega0_rad_s");
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":20,\"initial_state\":{\"ramp_s\":1}}", MYO_E_INVALID,
               "/initial_state/ramp_s", "only allowed with kind \"rest\"");
    /* a given initial state: its fractions only with kind given, all three, one per muscle */
#define GIVEN_HEAD PRESET_HEAD "\"horizon_s\":20,\"initial_state\":{\"kind\":\"given\","
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":20,\"initial_state\":{\"Mf\":[0,0,0]}}", MYO_E_INVALID,
               "/initial_state/Mf", "only allowed with kind \"given\"");
    EXPECT_MSG(GIVEN_HEAD "\"Ma\":[0.2,0.2,0.2],\"Mr\":[0.8,0.8,0.8]}}", MYO_E_INVALID,
               "/initial_state/Mf", "is required");
    EXPECT_MSG(GIVEN_HEAD "\"Ma\":[0.2,0.2,0.2],\"Mr\":[0.8,0.8],\"Mf\":[0,0,0]}}", MYO_E_INVALID,
               "/initial_state/Mr", "as many values as Ma (3), got 2");
    EXPECT_MSG(GIVEN_HEAD "\"Ma\":[0.2,0.2],\"Mr\":[0.8,0.8],\"Mf\":[0,0]}}", MYO_E_INVALID,
               "/initial_state/Ma", "one value per muscle (3)");
    EXPECT_MSG(GIVEN_HEAD "\"Ma\":0.2,\"Mr\":[0.8,0.8,0.8],\"Mf\":[0,0,0]}}", MYO_E_INVALID,
               "/initial_state/Ma", "expected an array");
    EXPECT_MSG(GIVEN_HEAD "\"Ma\":[0.2,0.2,0.2],\"Mr\":[0.7,0.8,0.8],\"Mf\":[0,0,0]}}",
               MYO_E_INVALID, "/initial_state/Mr/0", "must be 1 within 1e-06");
    {
        /* a wrongly typed fraction is reported once: no sum or count error about it */
        struct myo_error_list l;
        const char *j = GIVEN_HEAD "\"Ma\":[0.2,0.2,0.2],\"Mr\":[0.8,0.8,0.8],\"Mf\":[0,\"x\",0]}}";
        CHECK(decode(j, &problem_buf, &l) == MYO_E_INVALID);
        CHECK(l.count == 1 && strcmp(l.items[0].pointer, "/initial_state/Mf/1") == 0);
    }

    /* unknown and duplicate keys, at every level */
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":20,\"extra\":1}", MYO_E_INVALID, "/extra",
               "allowed keys: muscles, preset, load");
    INVALID(ONE_MUSCLE(",\"colour\":\"red\""), "/muscles/0/colour");
    INVALID(ONE_MUSCLE(",\"fatigue\":{\"KF\":1}"), "/muscles/0/fatigue/KF");
    INVALID(ONE_MUSCLE(",\"recruitment\":{\"c\":1}"), "/muscles/0/recruitment/c");
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"load\":{\"mass_kg\":1}}", "/load/mass_kg");
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"solver\":{\"tol\":1}}", "/solver/tol");
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"output\":{\"format\":1}}", "/output/format");
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"initial_state\":{\"ma\":1}}", "/initial_state/ma");
    INVALID("{\"preset\":\"elbow-flexors\",\"horizon_s\":20,\"objective\":{\"kind\":\"fatigue\","
            "\"p\":1}}",
            "/objective/p");
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"a/b~c\":1}", "/a~1b~0c"); /* RFC 6901 escaping */
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":20,\"horizon_s\":30}", MYO_E_INVALID, "/horizon_s",
               "duplicate key");
    EXPECT_MSG(PRESET_HEAD "\"horizon_s\":20,\"horizon\\u005fs\":30}", MYO_E_INVALID, "/horizon_s",
               "duplicate key");
    INVALID(ONE_MUSCLE(",\"fatigue\":{\"kf\":1,\"kf\":2}"), "/muscles/0/fatigue/kf");

    /* names */
    INVALID("{\"muscles\":[{\"name\":\"\",\"f0max_n\":1,\"moment_arm_m\":0.1}],\"load\":{"
            "\"weight_n\":20,\"com_distance_m\":0.279},\"objective\":{\"kind\":\"activation\"},"
            "\"horizon_s\":5}",
            "/muscles/0/name");
    EXPECT_MSG("{\"muscles\":[{\"name\":\"A\",\"f0max_n\":1,\"moment_arm_m\":0.1},{\"name\":"
               "\"B\",\"f0max_n\":1,\"moment_arm_m\":0.1},{\"name\":\"A\",\"f0max_n\":1,"
               "\"moment_arm_m\":0.1}],\"load\":{\"weight_n\":20,\"com_distance_m\":0.279},"
               "\"objective\":{\"kind\":\"activation\"},\"horizon_s\":5}",
               MYO_E_INVALID, "/muscles/2/name", "duplicates");
    EXPECT_MSG("{\"muscles\":[{\"name\":\"ABCDEFGHIJABCDEFGHIJABCDEFGHIJAB\",\"f0max_n\":1,"
               "\"moment_arm_m\":0.1}],\"load\":{\"weight_n\":20,\"com_distance_m\":0.279},"
               "\"objective\":{\"kind\":\"activation\"},\"horizon_s\":5}",
               MYO_E_INVALID, "/muscles/0/name", "shorter than 32");
    INVALID("{\"muscles\":[{\"name\":\"Biz\xc3\xa9ps\",\"f0max_n\":1,\"moment_arm_m\":0.1}],"
            "\"load\":{\"weight_n\":20,\"com_distance_m\":0.279},\"objective\":{\"kind\":"
            "\"activation\"},\"horizon_s\":5}",
            "/muscles/0/name");
    INVALID("{\"muscles\":[{\"name\":\"a b\",\"f0max_n\":1,\"moment_arm_m\":0.1}],"
            "\"load\":{\"weight_n\":20,\"com_distance_m\":0.279},\"objective\":{\"kind\":"
            "\"activation\"},\"horizon_s\":5}",
            "/muscles/0/name");

    /* validation rules reach the decoder with request pointers */
    INVALID(ONE_MUSCLE(",\"fibre_length_norm\":2"), "/muscles/0/fibre_length_norm");
    INVALID(ONE_MUSCLE(",\"fibre_velocity_norm\":-1"), "/muscles/0/fibre_velocity_norm");
    INVALID(ONE_MUSCLE(",\"max_excitation\":1.5"), "/muscles/0/max_excitation");
    INVALID(ONE_MUSCLE(",\"max_excitation\":-0.25"), "/muscles/0/max_excitation");
    INVALID(ONE_MUSCLE(",\"fatigue\":{\"ld\":0}"), "/muscles/0/fatigue/ld");
    INVALID(ONE_MUSCLE(",\"recruitment\":{\"a\":-1,\"b\":1}"), "/muscles/0/recruitment/a");
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"load\":{\"elbow_angle_deg\":0}}",
            "/load/elbow_angle_deg");
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"load\":{\"com_distance_m\":3}}",
            "/load/com_distance_m");
    INVALID("{\"preset\":\"elbow-flexors\",\"horizon_s\":20,\"objective\":{\"kind\":\"fatigue\","
            "\"exponent\":1}}",
            "/objective/exponent");
    INVALID("{\"preset\":\"elbow-flexors\",\"horizon_s\":20,\"objective\":{\"kind\":\"fatigue\","
            "\"regularization\":2}}",
            "/objective/regularization");
    EXPECT(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"intervals\":20001}}", MYO_E_LIMIT,
           "/discretization/intervals");
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"intervals\":1}}",
            "/discretization/intervals");
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"method\":\"fourier\","
                        "\"order\":51}}",
            "/discretization/order");
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"method\":\"fourier\","
                        "\"order\":5,\"intervals\":10}}",
            "/discretization/order");
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"initial_state\":{\"kind\":\"rest\",\"ramp_s\":20}}",
            "/initial_state/ramp_s");
    EXPECT(PRESET_HEAD "\"horizon_s\":20,\"output\":{\"sample_interval_s\":1e-6}}", MYO_E_LIMIT,
           "/output/sample_interval_s");
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"solver\":{\"tolerance\":1}}", "/solver/tolerance");
    EXPECT(PRESET_HEAD "\"horizon_s\":20,\"solver\":{\"time_limit_s\":3600}}", MYO_E_LIMIT,
           "/solver/time_limit_s");
    EXPECT(PRESET_HEAD "\"horizon_s\":20,\"solver\":{\"moment_band\":\"0.1%\"}}", MYO_E_INVALID,
           "/solver/moment_band");
    EXPECT(PRESET_HEAD "\"horizon_s\":20,\"solver\":{\"moment_band\":0}}", MYO_E_INVALID,
           "/solver/moment_band");
    EXPECT(PRESET_HEAD "\"horizon_s\":20,\"solver\":{\"linear_solver\":\"ma27\"}}", MYO_E_INVALID,
           "/solver/linear_solver");
    EXPECT(PRESET_HEAD "\"horizon_s\":20,\"solver\":{\"linear_solver\":1}}", MYO_E_INVALID,
           "/solver/linear_solver");
    EXPECT(PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"method\":\"fourier\"},"
                       "\"solver\":{\"linear_solver\":\"frontal\"}}",
           MYO_E_UNSUPPORTED, "/solver/linear_solver");
    EXPECT("{\"preset\":\"elbow-flexors\",\"objective\":{\"kind\":\"static_activation\"},"
           "\"horizon_s\":20,\"discretization\":{\"method\":\"fourier\"}}",
           MYO_E_UNSUPPORTED, "/discretization/method");
    EXPECT_MSG("{\"muscles\":[{\"name\":\"A\",\"f0max_n\":800,\"moment_arm_m\":0.05,"
               "\"fatigue\":{\"lr\":30}}],\"load\":{\"weight_n\":20,\"com_distance_m\":"
               "0.279},\"objective\":{\"kind\":\"activation\"},\"horizon_s\":5,"
               "\"discretization\":{\"method\":\"fourier\"}}",
               MYO_E_UNSUPPORTED, "/muscles/0/fatigue/lr", "ld = lr");

    /* operator limits */
    struct myo_limits lim;
    myo_limits_default(&lim);
    lim.max_intervals = 100;
    const char *r = MINIMAL;
    expect_n(r, strlen(r), &lim, MYO_E_LIMIT, "/discretization/intervals", "100", __LINE__);
    myo_limits_default(&lim);
    lim.max_muscles = 2;
    expect_n(r, strlen(r), &lim, MYO_E_LIMIT, "/muscles", NULL, __LINE__);

    /* several errors are all listed, in request order */
    struct myo_error_list l;
    CHECK(decode("{\"preset\":\"elbow-flexors\",\"objective\":{\"kind\":\"x\"},\"horizon_s\":-1,"
                 "\"solver\":{\"max_iterations\":0},\"zzz\":1}",
                 &problem_buf, &l) == MYO_E_INVALID);
    CHECK(l.count == 4);
    CHECK(has(&l, "/zzz", MYO_E_INVALID) && has(&l, "/objective/kind", MYO_E_INVALID));
    CHECK(has(&l, "/horizon_s", MYO_E_INVALID) && has(&l, "/solver/max_iterations", MYO_E_INVALID));
}

/* decode(encode(p)) == p, and encode is a fixed point. */
static void check_round_trip(const struct myo_problem *p, int line)
{
    struct myo_error err;
    char *a = myo_codec_encode_request(p, &err);
    if (a == NULL) {
        fprintf(stderr, "line %d: encode failed: %s\n", line, err.message);
        check_failures++;
        return;
    }
    struct myo_error_list l;
    if (decode(a, &problem_buf2, &l) != MYO_OK) {
        fprintf(stderr, "line %d: canonical form does not decode: %s\n", line, a);
        dump(&l);
        check_failures++;
    } else if (memcmp(p, &problem_buf2, sizeof *p) != 0) {
        fprintf(stderr, "line %d: decode(encode(p)) != p: %s\n", line, a);
        check_failures++;
    } else {
        char *b = myo_codec_encode_request(&problem_buf2, &err);
        if (b == NULL || strcmp(a, b) != 0) {
            fprintf(stderr, "line %d: encode is not a fixed point\n", line);
            check_failures++;
        }
        free(b);
    }
    free(a);
}

/* initial_state "after_job" (the service's jobs, here a fake lookup): the last sample of the
 * named job's result becomes a given state, exactly; an unknown or unfinished job, another
 * muscle set, or no lookup at all are errors with their pointers. */
#define AFTER_ID "0123456789abcdef0123456789abcdef"
static const char after_result[] =
    "{\"solver\":{},\"muscles\":["
    "{\"name\":\"BIC\",\"active\":[0.5,0.30000000000000004],\"resting\":[0.5,0.6],"
    "\"fatigued\":[0,0.09999999999999998]},"
    "{\"name\":\"BRA\",\"active\":[0.5,0.2],\"resting\":[0.5,0.75],\"fatigued\":[0,0.05]},"
    "{\"name\":\"BRD\",\"active\":[0.5,0.1],\"resting\":[0.5,0.5],\"fatigued\":[0,0.4]}]}";

static char *fake_result(void *user, const char *id, size_t *len, enum myo_codec_job_lookup *why)
{
    const char *text = user;
    if (strcmp(id, AFTER_ID) != 0) {
        *why = id[0] == 'f' ? MYO_CODEC_JOB_UNFINISHED : MYO_CODEC_JOB_UNKNOWN;
        return NULL;
    }
    *len = strlen(text);
    char *out = malloc(*len + 1);
    memcpy(out, text, *len + 1);
    *why = MYO_CODEC_JOB_FOUND;
    return out;
}

static void test_after_job(void)
{
    struct myo_problem *p = &problem_buf;
    struct myo_error_list l;
    struct myo_codec_jobs jobs = {fake_result, (void *)after_result};
    const char *req = PRESET_HEAD "\"horizon_s\":5,\"initial_state\":{\"kind\":\"after_job\","
                                  "\"job\":\"" AFTER_ID "\"}}";
    CHECK(myo_codec_decode_request_jobs(req, strlen(req), NULL, &jobs, p, &l) == MYO_OK);
    CHECK(p->initial_state.kind == MYO_INITIAL_GIVEN && p->initial_state.n_given == 3);
    CHECK(p->initial_state.ma[0] == 0.30000000000000004 && p->initial_state.mr[0] == 0.6);
    CHECK(p->initial_state.mf[0] == 0.09999999999999998 && p->initial_state.mf[2] == 0.4);
    CHECK(p->initial_state.ramp_s == 1.0);
    /* stored as kind given: the canonical request names the state, not the job */
    struct myo_error err;
    char *canon = myo_codec_encode_request(p, &err);
    CHECK(canon != NULL && strstr(canon, "\"kind\":\"given\",\"ramp_s\":1,"
                                         "\"Ma\":[0.30000000000000004,0.2,0.1]") != NULL);
    check_round_trip(p, __LINE__);
    free(canon);
    /* failures */
    const char *other = PRESET_HEAD "\"horizon_s\":5,\"initial_state\":{\"kind\":\"after_job\","
                                    "\"job\":\"f123456789abcdef0123456789abcdef\"}}";
    CHECK(myo_codec_decode_request_jobs(other, strlen(other), NULL, &jobs, p, &l) == MYO_E_INVALID);
    CHECK(l.count == 1 && strcmp(l.items[0].pointer, "/initial_state/job") == 0 &&
          strstr(l.items[0].message, "not finished") != NULL);
    other = PRESET_HEAD "\"horizon_s\":5,\"initial_state\":{\"kind\":\"after_job\","
                        "\"job\":\"a123456789abcdef0123456789abcdef\"}}";
    CHECK(myo_codec_decode_request_jobs(other, strlen(other), NULL, &jobs, p, &l) == MYO_E_INVALID);
    CHECK(l.count == 1 && strstr(l.items[0].message, "no such job") != NULL);
    other = "{\"muscles\":[{\"name\":\"BIC\",\"f0max_n\":849.29,\"moment_arm_m\":0.0483},"
            "{\"name\":\"BRD\",\"f0max_n\":101.56,\"moment_arm_m\":0.0687}],"
            "\"load\":{\"weight_n\":20,\"com_distance_m\":0.279},"
            "\"objective\":{\"kind\":\"fatigue\"},\"horizon_s\":5,"
            "\"initial_state\":{\"kind\":\"after_job\",\"job\":\"" AFTER_ID "\"}}";
    CHECK(myo_codec_decode_request_jobs(other, strlen(other), NULL, &jobs, p, &l) == MYO_E_INVALID);
    CHECK(l.count == 1 && strcmp(l.items[0].pointer, "/initial_state/job") == 0 &&
          strstr(l.items[0].message, "do not match") != NULL);
    /* the command line knows no jobs */
    EXPECT(req, MYO_E_UNSUPPORTED, "/initial_state/kind");
    INVALID(PRESET_HEAD "\"horizon_s\":5,\"initial_state\":{\"kind\":\"after_job\"}}",
            "/initial_state/job");
    INVALID(PRESET_HEAD
            "\"horizon_s\":5,\"initial_state\":{\"kind\":\"after_job\",\"job\":\"" AFTER_ID
            "\",\"Ma\":[0,0,0]}}",
            "/initial_state/Ma");
}

static void test_round_trip(void)
{
    static struct myo_problem p;
    const char *requests[] = {
        MINIMAL,
        PRESET_HEAD "\"horizon_s\":20,\"discretization\":{\"method\":\"fourier\",\"order\":3,"
                    "\"omega0_rad_s\":-0}}",
        "{\"preset\":\"elbow-flexors\",\"objective\":{\"kind\":\"static_activation\","
        "\"exponent\":2,\"regularization\":0},\"horizon_s\":20,\"initial_state\":{\"kind\":"
        "\"rest\",\"ramp_s\":0.30000000000000004},\"output\":{\"sample_interval_s\":0.1},"
        "\"solver\":{\"tolerance\":1e-12,\"max_iterations\":1,\"time_limit_s\":5e-324}}",
        "{\"muscles\":[{\"name\":\"A\",\"f0max_n\":1.0000000000000002,\"moment_arm_m\":"
        "2.2250738585072014e-308,\"fibre_length_norm\":0.4,\"fibre_velocity_norm\":-0.99999,"
        "\"fatigue\":{\"kf\":0.1,\"kr\":0,\"ld\":999.99999999999989,\"lr\":1e-300},"
        "\"recruitment\":{\"order\":\"reverse\",\"a\":-0.2,\"b\":0.5},"
        "\"max_excitation\":0.30000000000000004}],"
        "\"load\":{\"weight_n\":118.78,\"com_distance_m\":0.279,\"inertia_kgm2\":"
        "1.7976931348623157e-308,\"elbow_angle_deg\":179.99999999999997},"
        "\"objective\":{\"kind\":\"activation\"},\"horizon_s\":3600}",
        PRESET_HEAD "\"horizon_s\":20,\"initial_state\":{\"kind\":\"given\",\"ramp_s\":0.5,"
                    "\"Ma\":[0.1,0.30000000000000004,0],\"Mr\":[0.9,0.6,0.75],"
                    "\"Mf\":[0,0.1,0.25]}}",
    };
    for (size_t i = 0; i < sizeof requests / sizeof requests[0]; i++) {
        OK(requests[i], &p);
        check_round_trip(&p, __LINE__);
    }
    /* the canonical text: every field, shortest round-trip numbers */
    OK(MINIMAL, &p);
    struct myo_error err;
    char *s = myo_codec_encode_request(&p, &err);
    CHECK(s != NULL);
    CHECK(strstr(s, "\"f0max_n\":849.29,") != NULL);
    CHECK(strstr(s, "\"b\":0.5},\"max_excitation\":1}") != NULL);
    CHECK(strstr(s, "\"regularization\":1e-06}") != NULL);
    CHECK(strstr(s, "\"discretization\":{\"method\":\"collocation\",\"intervals\":300}") != NULL);
    CHECK(strstr(s, "\"initial_state\":{\"kind\":\"holding\"}") != NULL);
    CHECK(strstr(s,
                 "\"solver\":{\"tolerance\":1e-08,\"max_iterations\":3000,"
                 "\"time_limit_s\":60,\"moment_band\":0.002,\"linear_solver\":\"auto\"}") != NULL);
    free(s);

    /* a problem built in C: every enum and many doubles */
    for (int kind = 0; kind < 3; kind++) {
        for (int method = 0; method < 2; method++) {
            myo_problem_default(&p);
            myo_preset_apply(myo_preset_get(0), &p);
            p.objective.kind = (enum myo_objective_kind)kind;
            p.discretization.method = (enum myo_method)method;
            p.initial_state.kind = method ? MYO_INITIAL_REST : MYO_INITIAL_HOLDING;
            p.muscles[1].recruitment.order = MYO_RECRUIT_REVERSE;
            /* frontal is for collocation only */
            p.solver.linear_solver = (enum myo_linear_solver)(method ? 2 * (kind % 2) : kind);
            p.horizon_s = 1.0 / 3.0 + kind;
            p.muscles[0].f0max_n = 0.1 + 0.2;
            p.muscles[2].max_excitation = kind == 0 ? 0.0 : 1.0 / 3.0;
            if (method)
                p.initial_state.ramp_s = 0.1; /* not written (nor read back) when holding */
            if (kind == MYO_OBJECTIVE_STATIC && method == MYO_METHOD_FOURIER)
                continue; /* unsupported */
            CHECK(myo_problem_validate(&p, NULL, NULL) == MYO_OK);
            check_round_trip(&p, __LINE__);
        }
    }
    /* non-finite numbers cannot be encoded */
    myo_problem_default(&p);
    myo_preset_apply(myo_preset_get(0), &p);
    p.muscles[2].fatigue.kr = NAN;
    s = myo_codec_encode_request(&p, &err);
    CHECK(s == NULL && err.code == MYO_E_NUMERIC);
    CHECK(strcmp(err.pointer, "/muscles/2/fatigue/kr") == 0);
    p.muscles[2].fatigue.kr = 0;
    p.horizon_s = INFINITY;
    s = myo_codec_encode_request(&p, &err);
    CHECK(s == NULL && err.code == MYO_E_NUMERIC && strcmp(err.pointer, "/horizon_s") == 0);
}

/* ---- results ---- */

#define NS 7
static double series[6 * 3 + 2][NS];

static void fill_result(struct myo_result *r)
{
    static const double tricky[NS] = {
        0.0, -0.0, 0.1 + 0.2, 1.0 / 3.0, 5e-324, DBL_MAX, -2.2250738585072014e-308};
    myo_result_init(r);
    r->solver.status = MYO_OUTCOME_ACCEPTABLE;
    snprintf(r->solver.message, sizeof r->solver.message, "quote \" back\\slash\nnew\x01 \xff");
    r->solver.iterations = 31;
    r->solver.objective = 0.2305;
    r->solver.wall_time_s = 0.012;
    r->solver.constraint_violation = 1e-9;
    r->solver.method = "collocation";
    r->solver.intervals = 300;
    r->solver.refinements = 1;
    r->solver.variables = 5417;
    r->solver.constraints = 4213;
    r->n_samples = NS;
    r->n_muscles = 3;
    int k = 0;
    r->time_s = series[k++];
    r->moment_residual_nm = series[k++];
    for (int i = 0; i < 3; i++) {
        struct myo_muscle_series *m = &r->muscles[i];
        snprintf(m->name, sizeof m->name, "M%d", i);
        m->excitation = series[k++];
        m->active = series[k++];
        m->resting = series[k++];
        m->fatigued = series[k++];
        m->activation = series[k++];
        m->force_n = series[k++];
        m->indices.fatigue_s = 0.1 * i;
        m->indices.activation_s = 1.0 / (i + 3);
    }
    for (int a = 0; a < k; a++)
        for (int j = 0; j < NS; j++)
            series[a][j] = a == 0 ? j * 0.1 : (a % 3 == 0 ? tricky[j] : sin(a * 7.0 + j) * 1e3);
    r->demand_nm = 118.78 * 0.279;
    r->exponent = 3;
    r->indices.fatigue_s = 0.2305;
    r->indices.activation_s = 16.045;
    r->endurance_reached = false;
    r->endurance_s = NAN; /* ignored: not reached */
    r->verification.max_state_error = 1e-4;
    r->verification.max_moment_residual_nm = 0.02;
    r->verification.max_relative_moment_error = 6e-4;
    r->verification.settle_s = 1;
    r->verification.max_partition_error = 1e-15;
    r->verification.steps = 12345;
    r->verification.regime_switches = 17;
    r->verification.passed = true;
    strcpy(r->verification.message, "ok");
}

static int same(double a, double b)
{
    return memcmp(&a, &b, sizeof a) == 0; /* bit-exact: -0 is not 0 */
}

static const cJSON *get(const cJSON *o, const char *k)
{
    return cJSON_GetObjectItemCaseSensitive(o, k);
}

static void check_array(const cJSON *arr, const double *v, int n, const char *what)
{
    int ok = cJSON_IsArray(arr) && cJSON_GetArraySize(arr) == n;
    for (int i = 0; ok && i < n; i++)
        ok = same(cJSON_GetArrayItem(arr, i)->valuedouble, v[i]);
    if (!ok) {
        fprintf(stderr, "array %s does not round-trip\n", what);
        check_failures++;
    }
}

static void test_encode_result(void)
{
    static struct myo_result r;
    struct myo_error err;
    fill_result(&r);
    char *s = myo_codec_encode_result(&r, &err);
    CHECK(s != NULL);
    if (s == NULL)
        return;
    CHECK(strchr(s, '\n') == NULL); /* one line */
    cJSON *j = cJSON_Parse(s);
    CHECK(j != NULL);
    if (j == NULL) {
        free(s);
        return;
    }
    const cJSON *sv = get(j, "solver");
    CHECK(strcmp(get(sv, "status")->valuestring, "acceptable") == 0);
    CHECK(strcmp(get(sv, "message")->valuestring, "quote \" back\\slash\nnew\x01 \xef\xbf\xbd") ==
          0); /* U+FFFD for \xff */
    CHECK(get(sv, "iterations")->valuedouble == 31);
    CHECK(same(get(sv, "objective")->valuedouble, 0.2305));
    CHECK(same(get(sv, "constraint_violation")->valuedouble, 1e-9));
    CHECK(strcmp(get(sv, "method")->valuestring, "collocation") == 0);
    CHECK(get(sv, "intervals")->valuedouble == 300 && get(sv, "refinements")->valuedouble == 1);
    CHECK(get(sv, "variables")->valuedouble == 5417 && get(sv, "constraints")->valuedouble == 4213);
    check_array(get(j, "time_s"), r.time_s, NS, "time_s");
    check_array(get(j, "moment_residual_nm"), r.moment_residual_nm, NS, "moment_residual_nm");
    const cJSON *ms = get(j, "muscles");
    CHECK(cJSON_GetArraySize(ms) == 3);
    for (int i = 0; i < 3 && i < cJSON_GetArraySize(ms); i++) {
        const cJSON *m = cJSON_GetArrayItem(ms, i);
        CHECK(strcmp(get(m, "name")->valuestring, r.muscles[i].name) == 0);
        check_array(get(m, "excitation"), r.muscles[i].excitation, NS, "excitation");
        check_array(get(m, "active"), r.muscles[i].active, NS, "active");
        check_array(get(m, "resting"), r.muscles[i].resting, NS, "resting");
        check_array(get(m, "fatigued"), r.muscles[i].fatigued, NS, "fatigued");
        check_array(get(m, "activation"), r.muscles[i].activation, NS, "activation");
        check_array(get(m, "force_n"), r.muscles[i].force_n, NS, "force_n");
    }
    CHECK(same(get(j, "demand_nm")->valuedouble, 118.78 * 0.279));
    const cJSON *ix = get(j, "indices");
    CHECK(get(ix, "exponent")->valuedouble == 3);
    CHECK(same(get(ix, "fatigue_s")->valuedouble, 0.2305));
    CHECK(same(get(ix, "activation_s")->valuedouble, 16.045));
    const cJSON *pm = get(ix, "per_muscle");
    CHECK(cJSON_GetArraySize(pm) == 3);
    CHECK(same(get(cJSON_GetArrayItem(pm, 2), "activation_s")->valuedouble, 1.0 / 5));
    CHECK(cJSON_IsNull(get(j, "endurance_s")));
    const cJSON *v = get(j, "verification");
    CHECK(same(get(v, "max_relative_moment_error")->valuedouble, 6e-4));
    CHECK(get(v, "steps")->valuedouble == 12345 && get(v, "regime_switches")->valuedouble == 17);
    CHECK(cJSON_IsTrue(get(v, "passed")) && strcmp(get(v, "message")->valuestring, "ok") == 0);
    /* exactly the SPEC §3 members */
    static const char *top[] = {"solver",      "time_s",  "muscles",     "moment_residual_nm",
                                "demand_nm",   "indices", "endurance_s", "static_endurance_s",
                                "verification"};
    CHECK(cJSON_GetArraySize(j) == 9);
    for (int i = 0; i < 9; i++)
        CHECK(get(j, top[i]) != NULL);
    CHECK(cJSON_IsNull(get(j, "static_endurance_s")));
    cJSON_Delete(j);
    /* the shortest text */
    CHECK(strstr(s, "\"time_s\":[0,0.1,0.2,0.30000000000000004,0.4,0.5,0.6000000000000001]"));
    CHECK(strstr(s, ",-0,") != NULL && strstr(s, "4.94065645841247e-324") != NULL);
    free(s);

    /* endurance reached */
    r.endurance_reached = true;
    r.endurance_s = 23.0;
    r.solver.method = NULL;
    s = myo_codec_encode_result(&r, &err);
    CHECK(s != NULL && strstr(s, "\"endurance_s\":23,") != NULL);
    CHECK(s != NULL && strstr(s, "\"method\":null") != NULL);
    free(s);

    /* a non-finite number anywhere: MYO_E_NUMERIC with its pointer */
    struct {
        double *where;
        const char *pointer;
    } bad[] = {
        {&series[5][3], "/muscles/0/fatigued/3"},
        {&series[19][6], "/muscles/2/force_n/6"},
        {&series[0][0], "/time_s/0"},
        {&series[1][2], "/moment_residual_nm/2"},
        {&r.solver.objective, "/solver/objective"},
        {&r.demand_nm, "/demand_nm"},
        {&r.indices.fatigue_s, "/indices/fatigue_s"},
        {&r.muscles[1].indices.activation_s, "/indices/per_muscle/1/activation_s"},
        {&r.endurance_s, "/endurance_s"},
        {&r.verification.settle_s, "/verification/settle_s"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        double keep = *bad[i].where;
        *bad[i].where = i % 2 ? NAN : -INFINITY;
        s = myo_codec_encode_result(&r, &err);
        if (s != NULL || err.code != MYO_E_NUMERIC || strcmp(err.pointer, bad[i].pointer) != 0) {
            fprintf(stderr, "non-finite at %s: got %s at '%s'\n", bad[i].pointer,
                    myo_status_str(err.code), err.pointer);
            check_failures++;
        }
        free(s);
        *bad[i].where = keep;
    }
    /* two non-finite numbers: the first is named */
    series[7][1] = NAN;
    r.verification.max_state_error = NAN;
    s = myo_codec_encode_result(&r, &err);
    CHECK(s == NULL && strcmp(err.pointer, "/muscles/0/force_n/1") == 0);
    series[7][1] = 0;
    r.verification.max_state_error = 0;
    /* a NULL array with samples is an internal error */
    r.muscles[1].resting = NULL;
    s = myo_codec_encode_result(&r, &err);
    CHECK(s == NULL && err.code == MYO_E_INTERNAL);
    r.muscles[1].resting = series[10];
    /* an empty result */
    static struct myo_result empty;
    myo_result_init(&empty);
    s = myo_codec_encode_result(&empty, &err);
    CHECK(s != NULL && strstr(s, "\"time_s\":[],\"muscles\":[],") != NULL);
    CHECK(s != NULL && strstr(s, "\"status\":\"optimal\"") != NULL);
    free(s);
}

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* 3 muscles x 20001 samples: 400k numbers. Reports the time; fails only if absurd. */
static void test_encode_speed(void)
{
    enum { N = 20001 };
    static struct myo_result r;
    myo_result_init(&r);
    r.n_samples = N;
    r.n_muscles = 3;
    r.exponent = 3;
    r.solver.method = "collocation";
    double **arrays[20];
    int k = 0;
    arrays[k++] = &r.time_s;
    arrays[k++] = &r.moment_residual_nm;
    for (int i = 0; i < 3; i++) {
        struct myo_muscle_series *m = &r.muscles[i];
        snprintf(m->name, sizeof m->name, "M%d", i);
        arrays[k++] = &m->excitation;
        arrays[k++] = &m->active;
        arrays[k++] = &m->resting;
        arrays[k++] = &m->fatigued;
        arrays[k++] = &m->activation;
        arrays[k++] = &m->force_n;
    }
    for (int a = 0; a < k; a++) {
        *arrays[a] = malloc(N * sizeof(double));
        for (int j = 0; j < N; j++)
            (*arrays[a])[j] = a == 0 ? j * 0.001 : 0.5 + 0.5 * sin(0.001 * j * (a + 1));
    }
    struct myo_error err;
    double t0 = now_s();
    char *s = myo_codec_encode_result(&r, &err);
    double t1 = now_s();
    CHECK(s != NULL);
    printf("encode_result: 3 muscles x %d samples (%d numbers): %.3f s, %.1f MB\n", N, k * N,
           t1 - t0, s != NULL ? (double)strlen(s) / 1e6 : 0.0);
    cJSON *j = s != NULL ? cJSON_Parse(s) : NULL;
    CHECK(j != NULL);
    if (j != NULL)
        check_array(get(cJSON_GetArrayItem(get(j, "muscles"), 2), "force_n"), r.muscles[2].force_n,
                    N, "force_n (long)");
    cJSON_Delete(j);
    free(s);
    myo_result_deinit(&r);
}

static void test_other_encoders(void)
{
    struct myo_error err;
    struct myo_progress pr = {12, 1, 0.25, 1e-3, 2.5e-7, 0.75};
    char *s = myo_codec_encode_progress(&pr, &err);
    CHECK(s != NULL && strcmp(s, "{\"iteration\":12,\"pass\":1,\"objective\":0.25,"
                                 "\"inf_pr\":0.001,\"inf_du\":2.5e-07,\"elapsed_s\":0.75}") == 0);
    free(s);
    pr.inf_du = NAN;
    s = myo_codec_encode_progress(&pr, &err);
    CHECK(s == NULL && err.code == MYO_E_NUMERIC && strcmp(err.pointer, "/inf_du") == 0);

    s = myo_codec_encode_problem(404, "Not Found", NULL, NULL);
    CHECK(s != NULL && strcmp(s, "{\"type\":\"about:blank\",\"title\":\"Not Found\","
                                 "\"status\":404}") == 0);
    free(s);
    struct myo_error_list l;
    decode("{\"preset\":\"elbow-flexors\",\"objective\":{\"kind\":\"fatigue\"},"
           "\"horizon_s\":\"x\"}",
           &problem_buf, &l);
    s = myo_codec_encode_problem(422, "Unprocessable Content", "the request failed validation", &l);
    cJSON *j = s != NULL ? cJSON_Parse(s) : NULL;
    CHECK(j != NULL);
    if (j != NULL) {
        CHECK(strcmp(get(j, "type")->valuestring, "urn:myoshare:problem:validation") == 0);
        CHECK(get(j, "status")->valuedouble == 422);
        CHECK(strcmp(get(j, "detail")->valuestring, "the request failed validation") == 0);
        const cJSON *e = cJSON_GetArrayItem(get(j, "errors"), 0);
        CHECK(strcmp(get(e, "pointer")->valuestring, "/horizon_s") == 0);
        CHECK(strcmp(get(e, "code")->valuestring, "invalid") == 0);
        CHECK(strstr(get(e, "message")->valuestring, "expected a number") != NULL);
        CHECK(get(j, "errors_truncated") == NULL);
    }
    cJSON_Delete(j);
    free(s);
    decode("{", &problem_buf, &l);
    s = myo_codec_encode_problem(400, "Bad Request", NULL, &l);
    CHECK(s != NULL && strstr(s, "urn:myoshare:problem:parse") != NULL);
    CHECK(s != NULL && strstr(s, "\"pointer\":\"\"") != NULL);
    free(s);
    /* an unknown key with invalid UTF-8 cannot reach the decoder, but a caller's may */
    memset(&l, 0, sizeof l);
    myo_error_list_add(&l, MYO_E_LIMIT, "/x\xff", "m\x02");
    s = myo_codec_encode_problem(422, "t", "d", &l);
    CHECK(s != NULL && strstr(s, "\"/x\\ufffd\"") != NULL && strstr(s, "m\\u0002") != NULL);
    CHECK(s != NULL && strstr(s, "urn:myoshare:problem:limit") != NULL);
    free(s);

    s = myo_codec_encode_presets(&err);
    j = s != NULL ? cJSON_Parse(s) : NULL;
    CHECK(j != NULL);
    if (j != NULL) {
        const cJSON *p = cJSON_GetArrayItem(get(j, "presets"), 0);
        CHECK(strcmp(get(p, "name")->valuestring, "elbow-flexors") == 0);
        CHECK(strstr(get(p, "source")->valuestring, "Pigeon") != NULL);
        CHECK(get(p, "description") != NULL);
        const cJSON *m = get(p, "muscles");
        CHECK(cJSON_GetArraySize(m) == 3);
        CHECK(get(cJSON_GetArrayItem(m, 0), "f0max_n")->valuedouble == 849.29);
        CHECK(get(get(p, "load"), "weight_n")->valuedouble == 118.78);
    }
    cJSON_Delete(j);
    free(s);
}

static void test_locale(void)
{
    /* a host program with a comma decimal point still gets JSON numbers */
    const char *names[] = {"de_DE.UTF-8", "de_DE.utf8", "fr_FR.UTF-8", "nl_NL.UTF-8"};
    const char *got = NULL;
    for (size_t i = 0; i < 4 && got == NULL; i++)
        got = setlocale(LC_NUMERIC, names[i]);
    if (got == NULL) {
        printf("no comma locale installed: locale check skipped\n");
        return;
    }
    struct myo_progress pr = {1, 0, 0.25, 1.5, 2.5e-7, 0.75};
    struct myo_error err;
    char *s = myo_codec_encode_progress(&pr, &err);
    CHECK(s != NULL && strstr(s, "\"objective\":0.25,\"inf_pr\":1.5,") != NULL);
    free(s);
    static struct myo_problem p;
    OK(MINIMAL, &p);
    check_round_trip(&p, __LINE__);
    setlocale(LC_NUMERIC, "C");
}

/* muscles[].stimulation and output.stimulation_rate_hz: decoding errors with their pointers,
 * a channel number and a name, both quantities, and exact round trips. */
#define STIM(body) ONE_MUSCLE(",\"stimulation\":" body)
static void test_stimulation(void)
{
    static struct myo_problem p;
    OK(STIM("{\"channel\":3,\"frequency_hz\":30,\"pulse_width_us\":{\"threshold\":80,"
            "\"saturation\":350}}"),
       &p);
    const struct myo_stimulation *st = &p.muscles[0].stimulation;
    CHECK(st->enabled && st->channel_is_number && strcmp(st->channel, "3") == 0);
    CHECK(st->quantity == MYO_STIM_PULSE_WIDTH && st->threshold == 80 && st->saturation == 350);
    CHECK(st->frequency_hz == 30 && p.output.stimulation_rate_hz == 50);
    check_round_trip(&p, __LINE__);
    struct myo_error err;
    char *s = myo_codec_encode_request(&p, &err);
    CHECK(s != NULL &&
          strstr(s, "\"stimulation\":{\"channel\":3,\"frequency_hz\":30,"
                    "\"pulse_width_us\":{\"threshold\":80,\"saturation\":350}}") != NULL);
    CHECK(s != NULL && strstr(s, "\"stimulation_rate_hz\":50}") != NULL);
    free(s);
    OK("{\"muscles\":[{\"name\":\"BIC\",\"f0max_n\":849.29,\"moment_arm_m\":0.0483,"
       "\"stimulation\":{\"channel\":\"left-biceps\",\"frequency_hz\":25.5,\"current_ma\":{"
       "\"threshold\":0,\"saturation\":0.30000000000000004}}}],\"load\":{\"weight_n\":20,"
       "\"com_distance_m\":0.279},\"objective\":{\"kind\":\"activation\"},\"horizon_s\":5,"
       "\"output\":{\"stimulation_rate_hz\":33.3}}",
       &p);
    CHECK(st->enabled && !st->channel_is_number && strcmp(st->channel, "left-biceps") == 0);
    CHECK(st->quantity == MYO_STIM_CURRENT && st->saturation == 0.30000000000000004);
    CHECK(p.output.stimulation_rate_hz == 33.3);
    check_round_trip(&p, __LINE__);

    const char *pw = "\"pulse_width_us\":{\"threshold\":80,\"saturation\":350}";
    char b[512];
#define STIM_CASE(ptr, fmt, ...)                                                                   \
    do {                                                                                           \
        snprintf(b, sizeof b, STIM(fmt), __VA_ARGS__);                                             \
        INVALID(b, ptr);                                                                           \
    } while (0)
    STIM_CASE("/muscles/0/stimulation/channel", "{\"frequency_hz\":30,%s}", pw);
    STIM_CASE("/muscles/0/stimulation/channel", "{\"channel\":-1,\"frequency_hz\":30,%s}", pw);
    STIM_CASE("/muscles/0/stimulation/channel", "{\"channel\":1.5,\"frequency_hz\":30,%s}", pw);
    STIM_CASE("/muscles/0/stimulation/channel", "{\"channel\":true,\"frequency_hz\":30,%s}", pw);
    STIM_CASE("/muscles/0/stimulation/channel", "{\"channel\":\"\",\"frequency_hz\":30,%s}", pw);
    STIM_CASE("/muscles/0/stimulation/frequency_hz", "{\"channel\":1,%s}", pw);
    STIM_CASE("/muscles/0/stimulation/frequency_hz", "{\"channel\":1,\"frequency_hz\":-3,%s}", pw);
    STIM_CASE("/muscles/0/stimulation/pulse_width_us", "{\"channel\":1,\"frequency_hz\":30%s}", "");
    STIM_CASE("/muscles/0/stimulation/current_ma",
              "{\"channel\":1,\"frequency_hz\":30,%s,\"current_ma\":{\"threshold\":1,"
              "\"saturation\":2}}",
              pw);
    STIM_CASE("/muscles/0/stimulation/pulse_width_us/saturation",
              "{\"channel\":1,\"frequency_hz\":30,\"pulse_width_us\":{\"threshold\":%d}}", 80);
    STIM_CASE("/muscles/0/stimulation/pulse_width_us/saturation",
              "{\"channel\":1,\"frequency_hz\":30,\"pulse_width_us\":{\"threshold\":%d,"
              "\"saturation\":80}}",
              300);
    STIM_CASE("/muscles/0/stimulation/pulse_width_us/width",
              "{\"channel\":1,\"frequency_hz\":30,\"pulse_width_us\":{\"width\":%d}}", 80);
    STIM_CASE("/muscles/0/stimulation/amplitude", "{\"channel\":1,\"amplitude\":%d}", 3);
#undef STIM_CASE
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"output\":{\"stimulation_rate_hz\":0}}",
            "/output/stimulation_rate_hz");
    INVALID(PRESET_HEAD "\"horizon_s\":20,\"output\":{\"stimulation_rate_hz\":\"50\"}}",
            "/output/stimulation_rate_hz");
}

/* A copy of len bytes in an exact-size heap block (ASan sees any over-read). */
static char *exact_copy(const char *s, size_t len)
{
    char *c = malloc(len > 0 ? len : 1);
    memcpy(c, s, len);
    return c;
}

static char *export_n(const char *json, size_t len, enum myo_export_format f, size_t *n,
                      struct myo_error *err)
{
    char *copy = exact_copy(json, len);
    char *out = myo_codec_export_result(copy, len, f, n, err);
    free(copy);
    return out;
}

/* The next cell of a CSV row or .sto line, as a double that must be bitwise the expected one. */
static int cell_is(const char **p, char sep, double want)
{
    char *end = NULL;
    double got = strtod(*p, &end);
    int ok = end != *p && (*end == sep || *end == '\r' || *end == '\n') &&
             memcmp(&got, &want, sizeof got) == 0;
    if (!ok)
        fprintf(stderr, "cell %.30s: want %.17g\n", *p, want);
    *p = *end == sep ? end + 1 : end;
    return ok;
}

/* Result exports (codec.h): CSV and .sto of a result whose numbers are the hardest to print
 * (-0, 5e-324, DBL_MAX, 0.1 + 0.2), read back bitwise; the stimulation schedules encoded;
 * every truncation of a result and other malformed input refused with a pointer. */
static void test_export(void)
{
    static struct myo_result r;
    struct myo_error err;
    fill_result(&r);
    /* two channels (pointers into static storage: never deinit) */
    static double st_t[3] = {0, 0.02, 0.04}, st_u[2][3] = {{0, 0.5, 1}, {0.25, 0, 1e-7}},
                  st_v[2][3] = {{0, 215, 350}, {20.25, 0, 0}};
    r.stimulation.rate_hz = 50;
    r.stimulation.n_samples = 3;
    r.stimulation.time_s = st_t;
    r.stimulation.n_channels = 2;
    r.stimulation.channels[0] =
        (struct myo_channel_schedule){"7", true, 0, 30, MYO_STIM_PULSE_WIDTH, st_u[0], st_v[0]};
    r.stimulation.channels[1] =
        (struct myo_channel_schedule){"left-arm", false, 2, 25, MYO_STIM_CURRENT, st_u[1], st_v[1]};
    r.stimulation.delivered = (struct myo_schedule_check){0.0025, 0.01, 1, true, "ok"};
    char *json = myo_codec_encode_result(&r, &err);
    CHECK(json != NULL);
    if (json == NULL)
        return;
    CHECK(strstr(json,
                 "\"stimulation\":{\"rate_hz\":50,\"time_s\":[0,0.02,0.04],\"channels\":["
                 "{\"channel\":7,\"muscle\":\"M0\",\"frequency_hz\":30,\"quantity\":"
                 "\"pulse_width\",\"unit\":\"us\",\"excitation\":[0,0.5,1],\"value\":[0,215,"
                 "350]},{\"channel\":\"left-arm\",\"muscle\":\"M2\",\"frequency_hz\":25,"
                 "\"quantity\":\"current\",\"unit\":\"mA\",\"excitation\":[0.25,0,1e-07],"
                 "\"value\":[20.25,0,0]}],\"delivered\":{\"max_relative_moment_error\":0.0025,"
                 "\"moment_error_threshold\":0.01,\"settle_s\":1,\"passed\":true,\"message\":"
                 "\"ok\"}}") != NULL);
    size_t len = strlen(json), n = 0;

    char *csv = export_n(json, len, MYO_EXPORT_CSV, &n, &err);
    CHECK(csv != NULL && n == strlen(csv));
    if (csv != NULL) {
        const char *head = "time_s,M0.excitation,M0.active,M0.resting,M0.fatigued,M0.activation,"
                           "M0.force_n,M1.excitation,M1.active,M1.resting,M1.fatigued,"
                           "M1.activation,M1.force_n,M2.excitation,M2.active,M2.resting,"
                           "M2.fatigued,M2.activation,M2.force_n,moment_residual_nm\r\n";
        CHECK(strncmp(csv, head, strlen(head)) == 0);
        const char *p = csv + strlen(head);
        int rows = 0;
        for (int j = 0; j < NS && *p != '\0'; j++, rows++) {
            CHECK(cell_is(&p, ',', r.time_s[j]));
            for (int i = 0; i < 3; i++) {
                const struct myo_muscle_series *m = &r.muscles[i];
                const double *v[6] = {m->excitation, m->active,     m->resting,
                                      m->fatigued,   m->activation, m->force_n};
                for (int q = 0; q < 6; q++)
                    CHECK(cell_is(&p, ',', v[q][j]));
            }
            CHECK(cell_is(&p, ',', r.moment_residual_nm[j]));
            CHECK(p[0] == '\r' && p[1] == '\n');
            p += 2;
        }
        CHECK(rows == NS && *p == '\0');
        CHECK(strstr(csv, "0.30000000000000004") && strstr(csv, "4.94065645841247e-324") &&
              strstr(csv, ",-0,"));
        free(csv);
    }

    char *sto = export_n(json, len, MYO_EXPORT_STO, &n, &err);
    CHECK(sto != NULL);
    if (sto != NULL) {
        const char *head = "myoshare_excitations_and_states\nversion=1\nnRows=7\nnColumns=16\n"
                           "inDegrees=no\nendheader\ntime\tM0.excitation\tM0.activation\t"
                           "M0.active\tM0.resting\tM0.fatigued\tM1.excitation";
        CHECK(strncmp(sto, head, strlen(head)) == 0);
        const char *p = strstr(sto, "M2.fatigued\n");
        CHECK(p != NULL);
        p = p != NULL ? p + strlen("M2.fatigued\n") : sto + strlen(sto);
        int rows = 0;
        for (int j = 0; j < NS && *p != '\0'; j++, rows++) {
            CHECK(cell_is(&p, '\t', r.time_s[j]));
            for (int i = 0; i < 3; i++) {
                const struct myo_muscle_series *m = &r.muscles[i];
                const double *v[5] = {m->excitation, m->activation, m->active, m->resting,
                                      m->fatigued};
                for (int q = 0; q < 5; q++)
                    CHECK(cell_is(&p, '\t', v[q][j]));
            }
            CHECK(*p == '\n');
            p++;
        }
        CHECK(rows == NS && *p == '\0');
        free(sto);
    }

    char *sched = export_n(json, len, MYO_EXPORT_SCHEDULE, &n, &err);
    CHECK(sched != NULL && strcmp(sched, "time_s,7.pulse_width_us,left-arm.current_ma\r\n"
                                         "0,0,20.25\r\n0.02,215,0\r\n0.04,350,0\r\n") == 0);
    free(sched);
    r.stimulation.n_channels = 0; /* without channels: no "stimulation", no schedule */
    char *plain = myo_codec_encode_result(&r, &err);
    CHECK(plain != NULL && strstr(plain, "stimulation") == NULL);
    if (plain != NULL) {
        sched = export_n(plain, strlen(plain), MYO_EXPORT_SCHEDULE, &n, &err);
        CHECK(sched == NULL && err.code == MYO_E_PARSE && strcmp(err.pointer, "/stimulation") == 0);
        free(sched);
        free(plain);
    }
    r.stimulation.n_channels = 2;
    /* every proper prefix is refused (and read within its bytes: ASan); under valgrind every
     * 11th, which still cuts every kind of token */
    for (size_t k = 0; k < len; k += under_valgrind() ? 11 : 1) {
        char *out = export_n(json, k, (enum myo_export_format)(k % 3), NULL, &err);
        CHECK(out == NULL && err.code == MYO_E_PARSE);
        free(out);
    }
    free(json);

    /* not results, with the pointer of what is wrong */
    static const struct {
        const char *json, *pointer;
    } bad[] = {
        {"", ""},
        {"[1,2]", ""},
        {"{\"time_s\":[0,1]}", "/moment_residual_nm"},
        {"{\"time_s\":[],\"moment_residual_nm\":[],\"muscles\":[]}", "/time_s"},
        {"{\"time_s\":[0,1],\"moment_residual_nm\":[0]}", "/moment_residual_nm"},
        {"{\"time_s\":[0],\"moment_residual_nm\":[0],\"muscles\":[{\"name\":\"A\"}]}",
         "/muscles/0/excitation"},
        {"{\"time_s\":[0],\"moment_residual_nm\":[0],\"muscles\":[{\"excitation\":[0]}]}",
         "/muscles/0/name"},
        {"{\"time_s\":[0,\"x\"],\"moment_residual_nm\":[0]}", "/time_s"},
        {"{\"time_s\":[0],\"time_s\":[0],\"moment_residual_nm\":[0]}", "/time_s"},
        {"{\"time_s\":[0],\"moment_residual_nm\":[0],\"x\":\"unterminated}", "/x"},
        {"{\"time_s\":[0],\"moment_residual_nm\":[0]} {}", ""},
        {"{\"time_s\":[1e999999],\"moment_residual_nm\":[0]}", "/time_s"},
        {"{\"time_s\":[01],\"moment_residual_nm\":[0]}", "/time_s"},
        {"{\"time_s\":[1.],\"moment_residual_nm\":[0]}", "/time_s"},
        {"{\"time_s\":[-],\"moment_residual_nm\":[0]}", "/time_s"},
        {"{\"time_s\":[.5],\"moment_residual_nm\":[0]}", "/time_s"},
        {"{\"time_s\":[1e],\"moment_residual_nm\":[0]}", "/time_s"},
        {"{\"time_s\":[+1],\"moment_residual_nm\":[0]}", "/time_s"},
        {"{\"time_s\":[0x1],\"moment_residual_nm\":[0]}", "/time_s"},
        {"{\"time_s\":[1000000000000000000000000000000000000000000000000000000000000000000],"
         "\"moment_residual_nm\":[0]}",
         "/time_s"},
    };
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        char *out = export_n(bad[k].json, strlen(bad[k].json), MYO_EXPORT_CSV, NULL, &err);
        bool ok = out == NULL && err.code == MYO_E_PARSE &&
                  (bad[k].pointer[0] == '\0' || strcmp(err.pointer, bad[k].pointer) == 0);
        if (!ok) {
            fprintf(stderr, "export of %s: got %s at '%s': %s\n", bad[k].json,
                    out ? "a table" : myo_status_str(err.code), err.pointer, err.message);
            check_failures++;
        }
        free(out);
    }
    /* skipped members of any depth cost no stack: 100000 nested arrays */
    size_t deep = 100000;
    char *d = malloc(2 * deep + 64);
    CHECK(d != NULL);
    if (d == NULL)
        return;
    size_t k = (size_t)sprintf(d, "{\"x\":");
    memset(d + k, '[', deep);
    memset(d + k + deep, ']', deep);
    k += 2 * deep;
    k += (size_t)sprintf(d + k, ",\"time_s\":[0],\"moment_residual_nm\":[-0],\"muscles\":[]}");
    char *out = export_n(d, k, MYO_EXPORT_CSV, &n, &err);
    CHECK(out != NULL && strcmp(out, "time_s,moment_residual_nm\r\n0,-0\r\n") == 0);
    free(out);
    free(d);
    enum myo_export_format f;
    CHECK(myo_codec_export_format("csv", &f) && f == MYO_EXPORT_CSV);
    CHECK(myo_codec_export_format("sto", &f) && f == MYO_EXPORT_STO);
    CHECK(myo_codec_export_format("schedule", &f) && f == MYO_EXPORT_SCHEDULE);
    CHECK(!myo_codec_export_format("json", &f) && !myo_codec_export_format(NULL, &f));
}

/* muscles[].moment_arm_m as a polynomial in the elbow angle: decoded, evaluated at the
 * request's angle (once, here and by the solve), encoded back in the same form, and every bad
 * form with its pointer. */
#define ARM_HEAD "{\"muscles\":[{\"name\":\"A\",\"f0max_n\":900,\"moment_arm_m\":"
#define ARM_TAIL                                                                                   \
    "}],\"load\":{\"weight_n\":20,\"com_distance_m\":0.279,\"elbow_angle_deg\":60},"               \
    "\"objective\":{\"kind\":\"activation\"},\"horizon_s\":5}"
static void test_moment_arm(void)
{
    struct myo_problem *p = &problem_buf;
    OK(ARM_HEAD "{\"coefficients_m\":[0.02,3e-4,-1.5e-6],\"angle_unit\":\"deg\"}" ARM_TAIL, p);
    CHECK(p->muscles[0].arm.n_coef == 3 && !p->muscles[0].arm.radians);
    CHECK(p->muscles[0].arm.origin == 0.0 && p->muscles[0].arm.range_hi == 180.0);
    CHECK_CLOSE(p->muscles[0].moment_arm_m, 0.02 + 3e-4 * 60 - 1.5e-6 * 3600, 1e-17, 1e-15);
    check_round_trip(p, __LINE__);
    OK(ARM_HEAD "{\"coefficients_m\":[0.0483,1e-4],\"angle_unit\":\"rad\",\"origin\":1.5,"
                "\"range\":[0.5,2.5]}" ARM_TAIL,
       p);
    CHECK(p->muscles[0].arm.radians && p->muscles[0].arm.origin == 1.5);
    CHECK(p->muscles[0].arm.range_lo == 0.5 && p->muscles[0].arm.range_hi == 2.5);
    CHECK_CLOSE(p->muscles[0].moment_arm_m, 0.0483 + 1e-4 * (60 * M_PI / 180 - 1.5), 1e-17, 1e-15);
    check_round_trip(p, __LINE__);
    /* the constant form is unchanged */
    OK(ARM_HEAD "0.0483" ARM_TAIL, p);
    CHECK(p->muscles[0].arm.n_coef == 0 && p->muscles[0].moment_arm_m == 0.0483);

    INVALID(ARM_HEAD "\"0.05\"" ARM_TAIL, "/muscles/0/moment_arm_m");
    INVALID(ARM_HEAD "{\"angle_unit\":\"deg\"}" ARM_TAIL, "/muscles/0/moment_arm_m/coefficients_m");
    INVALID(ARM_HEAD "{\"coefficients_m\":[0.05]}" ARM_TAIL, "/muscles/0/moment_arm_m/angle_unit");
    INVALID(ARM_HEAD "{\"coefficients_m\":[0.05],\"angle_unit\":\"grad\"}" ARM_TAIL,
            "/muscles/0/moment_arm_m/angle_unit");
    INVALID(ARM_HEAD "{\"coefficients_m\":[],\"angle_unit\":\"deg\"}" ARM_TAIL,
            "/muscles/0/moment_arm_m/coefficients_m");
    EXPECT_MSG(ARM_HEAD
               "{\"coefficients_m\":[0.05,0,0,0,0,0,0,0,0],\"angle_unit\":\"deg\"}" ARM_TAIL,
               MYO_E_INVALID, "/muscles/0/moment_arm_m/coefficients_m", "1 to 8");
    INVALID(ARM_HEAD "{\"coefficients_m\":[0.05,\"x\"],\"angle_unit\":\"deg\"}" ARM_TAIL,
            "/muscles/0/moment_arm_m/coefficients_m/1");
    INVALID(ARM_HEAD "{\"coefficients_m\":0.05,\"angle_unit\":\"deg\"}" ARM_TAIL,
            "/muscles/0/moment_arm_m/coefficients_m");
    INVALID(ARM_HEAD "{\"coefficients_m\":[0.05],\"angle_unit\":\"deg\",\"degree\":0}" ARM_TAIL,
            "/muscles/0/moment_arm_m/degree");
    INVALID(ARM_HEAD "{\"coefficients_m\":[0.05],\"angle_unit\":\"deg\",\"range\":[10]}" ARM_TAIL,
            "/muscles/0/moment_arm_m/range");
    EXPECT_MSG(ARM_HEAD
               "{\"coefficients_m\":[0.05],\"angle_unit\":\"deg\",\"range\":[10,50]}" ARM_TAIL,
               MYO_E_INVALID, "/load/elbow_angle_deg",
               "60 deg (60 deg) is outside the range [10, 50] deg");
    EXPECT_MSG(ARM_HEAD "{\"coefficients_m\":[0.05,-1e-3],\"angle_unit\":\"deg\"}" ARM_TAIL,
               MYO_E_INVALID, "/muscles/0/moment_arm_m", "at the elbow angle 60 deg");
}

int main(void)
{
    test_decode_valid();
    test_parse_errors();
    test_parse_errors_binary();
    test_hostile();
    test_structure_errors();
    test_field_errors();
    test_round_trip();
    test_moment_arm();
    test_stimulation();
    test_export();
    test_after_job();
    test_encode_result();
    test_encode_speed();
    test_other_encoders();
    test_locale();
    CHECK_DONE();
}
