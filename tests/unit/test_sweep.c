/* tests/unit/test_sweep.c — sweep documents to variant requests (src/codec/sweep.c): the order
 * and count of a grid and of variants x grid, pointer escaping, members created, presets
 * written out, the pointers of every error, the variant limit, the summary's rows and CSV, and
 * the service's plan (src/codec/sweep_plan.c).
 * Each variant's request is checked by decoding it with the request decoder, independently of
 * how it was built.
 */
#include <stdbool.h>
#include <string.h>

#include "check.h"
#include "myoshare/codec.h"
#include "myoshare/sweep.h"

static struct myo_problem pb; /* ~10 kB: off the stack */

#define BASE                                                                                       \
    "{\"muscles\":[{\"name\":\"BIC\",\"f0max_n\":849.29,\"moment_arm_m\":0.0483},"                 \
    "{\"name\":\"BRA\",\"f0max_n\":583.76,\"moment_arm_m\":0.0303},"                               \
    "{\"name\":\"BRD\",\"f0max_n\":101.56,\"moment_arm_m\":0.0687}],"                              \
    "\"load\":{\"weight_n\":118.78,\"com_distance_m\":0.279},"                                     \
    "\"objective\":{\"kind\":\"activation\"},\"horizon_s\":20}"

static enum myo_status expand(const char *doc, const struct myo_sweep_settings *settings,
                              struct myo_sweep *sw, struct myo_error_list *errors)
{
    return myo_sweep_expand(doc, strlen(doc), settings, sw, errors);
}

/* Decodes variant k of sw into pb; true when it decodes. */
static bool decode_variant(const struct myo_sweep *sw, int k)
{
    struct myo_error_list errors;
    if (k >= sw->n_variants)
        return false;
    return myo_codec_decode_request(sw->variants[k].request, sw->variants[k].request_len, NULL, &pb,
                                    &errors) == MYO_OK;
}

/* The expansion fails with code and has an error at pointer whose message holds text. */
static void check_error(const char *doc, enum myo_status code, const char *pointer,
                        const char *text)
{
    struct myo_sweep sw;
    struct myo_error_list errors;
    enum myo_status st = expand(doc, NULL, &sw, &errors);
    CHECK(st == code);
    CHECK(sw.n_variants == 0 && sw.variants == NULL);
    bool found = false;
    for (int i = 0; i < errors.count; i++)
        if (strcmp(errors.items[i].pointer, pointer) == 0 &&
            (text == NULL || strstr(errors.items[i].message, text) != NULL))
            found = true;
    if (!found) {
        fprintf(stderr, "expected %s (%s) for %s; got:\n", pointer, text ? text : "", doc);
        for (int i = 0; i < errors.count; i++)
            fprintf(stderr, "  %s: %s\n", errors.items[i].pointer, errors.items[i].message);
    }
    CHECK(found);
    myo_sweep_deinit(&sw);
}

static void test_grid_order(void)
{
    const char *doc = "{\"base\":" BASE ",\"grid\":{\"/load/weight_n\":[50,80,100],"
                      "\"/horizon_s\":[5,10]}}";
    struct myo_sweep sw;
    struct myo_error_list errors;
    CHECK(expand(doc, NULL, &sw, &errors) == MYO_OK);
    CHECK(sw.n_variants == 6);
    const double w[6] = {50, 50, 80, 80, 100, 100}, h[6] = {5, 10, 5, 10, 5, 10};
    for (int k = 0; k < sw.n_variants && k < 6; k++) {
        CHECK(decode_variant(&sw, k));
        CHECK(pb.load.weight_n == w[k]);
        CHECK(pb.horizon_s == h[k]);
        CHECK(pb.n_muscles == 3);
        CHECK(sw.variants[k].grid_index == k);
        CHECK(sw.variants[k].variants_index == -1);
        /* the next value of the last axis (horizon_s, numbers): a neighbour to start from */
        CHECK(sw.variants[k].neighbour == (k % 2 == 1 ? k - 1 : -1));
    }
    CHECK(strcmp(sw.variants[0].variant, "{\"/load/weight_n\":50,\"/horizon_s\":5}") == 0);
    CHECK(strcmp(sw.variants[5].variant, "{\"/load/weight_n\":100,\"/horizon_s\":10}") == 0);
    myo_sweep_deinit(&sw);
    myo_sweep_deinit(&sw); /* twice is fine */
}

static void test_variants_times_grid(void)
{
    const char *doc = "{\"base\":" BASE ",\"variants\":[{\"/objective/kind\":\"activation\"},"
                      "{\"/objective/kind\":\"fatigue\",\"/objective/exponent\":2}],"
                      "\"grid\":{\"/load/weight_n\":[50,80,100]}}";
    struct myo_sweep sw;
    struct myo_error_list errors;
    CHECK(expand(doc, NULL, &sw, &errors) == MYO_OK);
    CHECK(sw.n_variants == 6);
    for (int k = 0; k < sw.n_variants && k < 6; k++) {
        CHECK(decode_variant(&sw, k));
        CHECK(pb.objective.kind == (k < 3 ? MYO_OBJECTIVE_ACTIVATION : MYO_OBJECTIVE_FATIGUE));
        CHECK(pb.objective.exponent == (k < 3 ? 3 : 2));
        CHECK(pb.load.weight_n == (k % 3 == 0 ? 50 : k % 3 == 1 ? 80 : 100));
        CHECK(sw.variants[k].variants_index == k / 3);
        CHECK(sw.variants[k].grid_index == k % 3);
        /* within each entry of variants only: across entries the objective differs */
        CHECK(sw.variants[k].neighbour == (k % 3 != 0 ? k - 1 : -1));
    }
    CHECK(strcmp(sw.variants[4].variant, "{\"/objective/kind\":\"fatigue\","
                                         "\"/objective/exponent\":2,\"/load/weight_n\":80}") == 0);
    myo_sweep_deinit(&sw);

    /* variants alone; an empty entry is the base itself, the same problem */
    doc = "{\"base\":" BASE ",\"variants\":[{},{\"/horizon_s\":7.5}]}";
    CHECK(expand(doc, NULL, &sw, &errors) == MYO_OK);
    CHECK(sw.n_variants == 2);
    CHECK(strcmp(sw.variants[0].variant, "{}") == 0);
    CHECK(sw.variants[1].grid_index == -1 && sw.variants[1].variants_index == 1);
    CHECK(sw.variants[0].neighbour == -1 && sw.variants[1].neighbour == -1); /* no grid */
    CHECK(decode_variant(&sw, 1) && pb.horizon_s == 7.5);
    CHECK(decode_variant(&sw, 0));
    char *a = myo_codec_encode_request(&pb, NULL);
    struct myo_error_list e2;
    CHECK(myo_codec_decode_request(BASE, strlen(BASE), NULL, &pb, &e2) == MYO_OK);
    char *b = myo_codec_encode_request(&pb, NULL);
    CHECK(a != NULL && b != NULL && strcmp(a, b) == 0);
    free(a);
    free(b);
    myo_sweep_deinit(&sw);
}

/* A neighbour is the previous value of a numeric last axis: not along a string axis, not
 * next to a string value, not across the other axes' steps. */
static void test_neighbours(void)
{
    struct myo_sweep sw;
    struct myo_error_list errors;
    const char *doc = "{\"base\":" BASE ",\"grid\":{\"/horizon_s\":[5,10],"
                      "\"/objective/kind\":[\"activation\",\"fatigue\"]}}";
    CHECK(expand(doc, NULL, &sw, &errors) == MYO_OK);
    CHECK(sw.n_variants == 4);
    for (int k = 0; k < sw.n_variants; k++)
        CHECK(sw.variants[k].neighbour == -1);
    myo_sweep_deinit(&sw);
    doc = "{\"base\":" BASE ",\"grid\":{\"/objective/kind\":[\"activation\",\"fatigue\"],"
          "\"/load/weight_n\":[50,60,70]}}";
    CHECK(expand(doc, NULL, &sw, &errors) == MYO_OK);
    CHECK(sw.n_variants == 6);
    const int want[6] = {-1, 0, 1, -1, 3, 4};
    for (int k = 0; k < sw.n_variants && k < 6; k++)
        CHECK(sw.variants[k].neighbour == want[k]);
    myo_sweep_deinit(&sw);
}

/* A sweep over the elbow angle with moment arms as polynomials in it: every angle is checked
 * before anything runs, the range on the grid's value, the sign of the arm on its field. */
static void test_posture_errors(void)
{
#define ARM_BASE(range)                                                                            \
    "{\"base\":{\"muscles\":[{\"name\":\"A\",\"f0max_n\":900,\"moment_arm_m\":"                    \
    "{\"coefficients_m\":[0.05,-3e-4],\"angle_unit\":\"deg\"" range "}}],"                         \
    "\"load\":{\"weight_n\":20,\"com_distance_m\":0.279},\"objective\":{\"kind\":"                 \
    "\"activation\"},\"horizon_s\":5},\"grid\":{\"/load/elbow_angle_deg\":[90,120,170]}}"
    check_error(ARM_BASE(",\"range\":[30,150]"), MYO_E_INVALID, "/grid/~1load~1elbow_angle_deg/2",
                "variant 2: /load/elbow_angle_deg: 170 deg (170 deg) is outside the range");
    check_error(ARM_BASE(""), MYO_E_INVALID, "/base/muscles/0/moment_arm_m",
                "variant 2: /muscles/0/moment_arm_m: gives ");
    struct myo_sweep sw;
    struct myo_error_list errors;
    const char *ok =
        "{\"base\":{\"muscles\":[{\"name\":\"A\",\"f0max_n\":900,\"moment_arm_m\":"
        "{\"coefficients_m\":[0.05,-3e-4],\"angle_unit\":\"deg\"}}],\"load\":{"
        "\"weight_n\":20,\"com_distance_m\":0.279},\"objective\":{\"kind\":"
        "\"activation\"},\"horizon_s\":5},\"grid\":{\"/load/elbow_angle_deg\":[30,150]}}";
    CHECK(expand(ok, NULL, &sw, &errors) == MYO_OK);
    CHECK(sw.n_variants == 2);
    /* each variant's request decodes with its own arm: R(theta) at its angle */
    CHECK(decode_variant(&sw, 0) && fabs(pb.muscles[0].moment_arm_m - (0.05 - 3e-4 * 30)) < 1e-15);
    CHECK(decode_variant(&sw, 1) && fabs(pb.muscles[0].moment_arm_m - (0.05 - 3e-4 * 150)) < 1e-15);
    myo_sweep_deinit(&sw);
#undef ARM_BASE
}

static void test_members_created(void)
{
    /* a member the base lacks, and an object on the way to it */
    const char *doc = "{\"base\":" BASE ",\"grid\":{\"/discretization/intervals\":[50],"
                      "\"/muscles/1/max_excitation\":[0.4],\"/load/elbow_angle_deg\":[60]}}";
    struct myo_sweep sw;
    struct myo_error_list errors;
    CHECK(expand(doc, NULL, &sw, &errors) == MYO_OK);
    CHECK(sw.n_variants == 1);
    CHECK(decode_variant(&sw, 0));
    CHECK(pb.discretization.intervals == 50);
    CHECK(pb.muscles[1].max_excitation == 0.4);
    CHECK(pb.muscles[0].max_excitation == 1);
    CHECK(pb.load.elbow_angle_deg == 60);
    CHECK(pb.load.weight_n == 118.78);
    myo_sweep_deinit(&sw);

    /* a preset base: its muscles and load written out, the base's load members kept */
    doc = "{\"base\":{\"preset\":\"elbow-flexors\",\"load\":{\"weight_n\":90},"
          "\"objective\":{\"kind\":\"fatigue\"},\"horizon_s\":10},"
          "\"variants\":[{\"/muscles/2/max_excitation\":0},{\"/muscles/0/recruitment/order\":"
          "\"reverse\"}]}";
    CHECK(expand(doc, NULL, &sw, &errors) == MYO_OK);
    CHECK(sw.n_variants == 2);
    CHECK(strstr(sw.variants[0].request, "preset") == NULL);
    CHECK(decode_variant(&sw, 0));
    const struct myo_preset *preset = myo_preset_find("elbow-flexors");
    CHECK(preset != NULL && pb.n_muscles == preset->n_muscles);
    CHECK(pb.muscles[2].max_excitation == 0);
    CHECK(pb.muscles[0].f0max_n == preset->muscles[0].f0max_n);
    CHECK(pb.load.weight_n == 90);
    CHECK(pb.load.com_distance_m == preset->load.com_distance_m);
    CHECK(decode_variant(&sw, 1));
    CHECK(pb.muscles[0].recruitment.order == MYO_RECRUIT_REVERSE);
    CHECK(pb.muscles[1].recruitment.order == MYO_RECRUIT_NORMAL);
    myo_sweep_deinit(&sw);

    /* a preset base without /muscles pointers keeps its preset, and a created /load */
    doc = "{\"base\":{\"preset\":\"elbow-flexors\",\"objective\":{\"kind\":\"fatigue\"},"
          "\"horizon_s\":10},\"grid\":{\"/load/weight_n\":[60]}}";
    CHECK(expand(doc, NULL, &sw, &errors) == MYO_OK);
    CHECK(sw.n_variants == 1 && strstr(sw.variants[0].request, "\"preset\"") != NULL);
    CHECK(decode_variant(&sw, 0) && pb.load.weight_n == 60 &&
          pb.load.com_distance_m == preset->load.com_distance_m);
    myo_sweep_deinit(&sw);
}

static void test_escaping(void)
{
    /* ~1 is '/' and ~0 is '~' in a key: the keys "a/b" and "c~d" are created in /load, and the
     * decoder, which does not know them, names them by their own escaped pointers; the error
     * is reported at the grid's key (escaped once more as one token) */
    check_error("{\"base\":" BASE ",\"grid\":{\"/load/a~1b\":[1]}}", MYO_E_INVALID,
                "/grid/~1load~1a~01b", "/load/a~1b: unknown key");
    check_error("{\"base\":" BASE ",\"variants\":[{\"/load/c~0d\":1}]}", MYO_E_INVALID,
                "/variants/0/~1load~1c~00d", "/load/c~0d: unknown key");
    check_error("{\"base\":" BASE ",\"grid\":{\"/x~2\":[1]}}", MYO_E_INVALID, "/grid/~1x~02",
                "'~'");
    check_error("{\"base\":" BASE ",\"grid\":{\"/x~\":[1]}}", MYO_E_INVALID, "/grid/~1x~0", "'~'");
    /* a string that needs escaping: the variant's text escapes it as JSON; this one is not a
     * muscle name (letters, digits, '_', '.', '-') */
    check_error("{\"base\":" BASE ",\"variants\":[{\"/muscles/0/name\":\"B\\\"I/C\"}]}",
                MYO_E_INVALID, "/variants/0/~1muscles~10~1name", "may contain only");
    const char *doc = "{\"base\":" BASE ",\"variants\":[{\"/muscles/0/name\":\"B_I.C-2\"}]}";
    struct myo_sweep sw;
    struct myo_error_list errors;
    CHECK(expand(doc, NULL, &sw, &errors) == MYO_OK);
    CHECK(sw.n_variants == 1 &&
          strcmp(sw.variants[0].variant, "{\"/muscles/0/name\":\"B_I.C-2\"}") == 0);
    CHECK(decode_variant(&sw, 0) && strcmp(pb.muscles[0].name, "B_I.C-2") == 0);
    myo_sweep_deinit(&sw);
}

static void test_bad_pointers(void)
{
    check_error("{\"base\":" BASE ",\"grid\":{\"/muscles/5/f0max_n\":[1]}}", MYO_E_INVALID,
                "/grid/~1muscles~15~1f0max_n", "array of 3 elements");
    check_error("{\"base\":" BASE ",\"grid\":{\"/muscles/-/f0max_n\":[1]}}", MYO_E_INVALID,
                "/grid/~1muscles~1-~1f0max_n", "not one of its indices");
    check_error("{\"base\":" BASE ",\"grid\":{\"/muscles/01/f0max_n\":[1]}}", MYO_E_INVALID,
                "/grid/~1muscles~101~1f0max_n", "not one of its indices");
    check_error("{\"base\":" BASE ",\"variants\":[{\"load/weight_n\":1}]}", MYO_E_INVALID,
                "/variants/0/load~1weight_n", "starting with '/'");
    check_error("{\"base\":" BASE ",\"variants\":[{\"\":{}}]}", MYO_E_INVALID, "/variants/0/",
                "starting with '/'");
    check_error("{\"base\":" BASE ",\"grid\":{\"/horizon_s/x\":[1]}}", MYO_E_INVALID,
                "/grid/~1horizon_s~1x", "/horizon_s is a number");
    check_error("{\"base\":" BASE ",\"grid\":{\"/initial_state/Ma/0\":[1]}}", MYO_E_INVALID,
                "/grid/~1initial_state~1Ma~10", "not the elements of an array");
    /* an unknown field: the key, not the value, is reported */
    check_error("{\"base\":" BASE ",\"grid\":{\"/load/weight\":[1,2]}}", MYO_E_INVALID,
                "/grid/~1load~1weight", "unknown key");
}

static void test_bad_values(void)
{
    /* the example: a negative weight in variant 2 */
    const char *doc =
        "{\"base\":" BASE ",\"variants\":[{},{\"/load/weight_n\":50},{\"/load/weight_n\":-5}]}";
    struct myo_sweep sw;
    struct myo_error_list errors;
    CHECK(expand(doc, NULL, &sw, &errors) == MYO_E_INVALID);
    CHECK(errors.count == 1);
    CHECK(strcmp(errors.items[0].pointer, "/variants/2/~1load~1weight_n") == 0);
    CHECK(strstr(errors.items[0].message, "variant 2: /load/weight_n: ") ==
          errors.items[0].message);
    CHECK(errors.items[0].code == MYO_E_INVALID);
    CHECK(sw.n_variants == 0 && sw.variants == NULL);
    /* a grid value: its index in the axis; the variant index in the message */
    check_error("{\"base\":" BASE ",\"variants\":[{},{}],\"grid\":{\"/horizon_s\":[5,-1]}}",
                MYO_E_INVALID, "/grid/~1horizon_s/1", "variant 1: /horizon_s: ");
    check_error("{\"base\":" BASE ",\"grid\":{\"/objective/kind\":[\"fatigue\",\"tiredness\"]}}",
                MYO_E_INVALID, "/grid/~1objective~1kind/1", "must be one of");
    check_error("{\"base\":" BASE ",\"grid\":{\"/horizon_s\":[\"20\"]}}", MYO_E_INVALID,
                "/grid/~1horizon_s/0", "expected a number");
    check_error("{\"base\":" BASE ",\"grid\":{\"/horizon_s\":[1e999]}}", MYO_E_INVALID,
                "/grid/~1horizon_s/0", "finite");
    /* an object value: the rest of the field's pointer follows the value's place */
    check_error("{\"base\":" BASE ",\"variants\":[{\"/load\":{\"weight_n\":-1,"
                "\"com_distance_m\":0.279}}]}",
                MYO_E_INVALID, "/variants/0/~1load/weight_n", "variant 0: /load/weight_n");
    /* the base's own fault, once for all variants */
    doc = "{\"base\":{\"preset\":\"elbow-flexors\",\"objective\":{\"kind\":\"fatigue\"},"
          "\"horizon_s\":-3},\"grid\":{\"/load/weight_n\":[50,60,70]}}";
    CHECK(expand(doc, NULL, &sw, &errors) == MYO_E_INVALID);
    CHECK(errors.count == 1 && strcmp(errors.items[0].pointer, "/base/horizon_s") == 0);
    /* one bad grid value is one error, however many variants use it */
    doc = "{\"base\":" BASE ",\"variants\":[{},{},{}],\"grid\":{\"/horizon_s\":[-1,5]}}";
    CHECK(expand(doc, NULL, &sw, &errors) == MYO_E_INVALID);
    CHECK(errors.count == 1 && strcmp(errors.items[0].pointer, "/grid/~1horizon_s/0") == 0);
    /* a limit of the request decoder, through the sweep's limits */
    struct myo_limits lim;
    myo_limits_default(&lim);
    lim.max_intervals = 100;
    struct myo_sweep_settings set;
    myo_sweep_settings_default(&set);
    set.limits = &lim;
    doc = "{\"base\":" BASE ",\"grid\":{\"/discretization/intervals\":[50,200]}}";
    CHECK(expand(doc, &set, &sw, &errors) == MYO_E_LIMIT);
    CHECK(errors.count == 1 &&
          strcmp(errors.items[0].pointer, "/grid/~1discretization~1intervals/1") == 0);
    CHECK(expand(doc, NULL, &sw, &errors) == MYO_OK && sw.n_variants == 2);
    myo_sweep_deinit(&sw);
    /* after_job needs the service */
    check_error("{\"base\":" BASE ",\"variants\":[{\"/initial_state\":{\"kind\":\"after_job\","
                "\"job\":\"x\"}}]}",
                MYO_E_UNSUPPORTED, "/variants/0/~1initial_state/kind", "after_job");
}

static void test_structure(void)
{
    check_error("{\"base\":" BASE ",\"grid\":{\"/horizon_s\":[1]},\"extra\":1}", MYO_E_INVALID,
                "/extra", "unknown key");
    check_error("{\"grid\":{\"/horizon_s\":[1]}}", MYO_E_INVALID, "/base", "required");
    check_error("{\"base\":[],\"grid\":{\"/horizon_s\":[1]}}", MYO_E_INVALID, "/base", "object");
    check_error("{\"base\":" BASE "}", MYO_E_INVALID, "", "grid or variants");
    check_error("{\"base\":" BASE ",\"grid\":{}}", MYO_E_INVALID, "/grid", "empty object");
    check_error("{\"base\":" BASE ",\"grid\":{\"/horizon_s\":[]}}", MYO_E_INVALID,
                "/grid/~1horizon_s", "empty array");
    check_error("{\"base\":" BASE ",\"grid\":{\"/horizon_s\":5}}", MYO_E_INVALID,
                "/grid/~1horizon_s", "a number");
    check_error("{\"base\":" BASE ",\"grid\":{\"/horizon_s\":[5],\"/horizon_s\":[6]}}",
                MYO_E_INVALID, "/grid/~1horizon_s", "duplicate");
    check_error("{\"base\":" BASE ",\"variants\":{}}", MYO_E_INVALID, "/variants", "array");
    check_error("{\"base\":" BASE ",\"variants\":[]}", MYO_E_INVALID, "/variants", "empty");
    check_error("{\"base\":" BASE ",\"variants\":[{},3]}", MYO_E_INVALID, "/variants/1",
                "a number");
    check_error("{\"base\":" BASE ",\"variants\":[{\"/horizon_s\":5}],\"grid\":{\"/horizon_s\":"
                "[6]}}",
                MYO_E_INVALID, "/variants/0/~1horizon_s", "also an axis");
    check_error("[1]", MYO_E_INVALID, "", "expected an object");
    /* as strict as a request */
    check_error("{\"base\":" BASE ",\"grid\":{\"/horizon_s\":[01]}}", MYO_E_PARSE, "",
                "byte offset");
    check_error("{\"base\":" BASE ",\"grid\":{\"/horizon_s\":[1.]}}", MYO_E_PARSE, "", NULL);
    check_error("{\"base\":", MYO_E_PARSE, "", "byte offset");
    struct myo_sweep sw;
    struct myo_error_list errors;
    CHECK(myo_sweep_expand(NULL, 0, NULL, &sw, &errors) == MYO_E_PARSE);
}

static void test_limits(void)
{
    /* the default limit: 100 variants */
    check_error("{\"base\":" BASE ",\"grid\":{\"/load/weight_n\":[1,2,3,4,5,6,7,8,9,10,11],"
                "\"/horizon_s\":[1,2,3,4,5,6,7,8,9,10]}}",
                MYO_E_LIMIT, "/grid", "110 variants");
    struct myo_sweep sw;
    struct myo_error_list errors;
    const char *ten = "{\"base\":" BASE ",\"grid\":{\"/load/weight_n\":[1,2,3,4,5,6,7,8,9,10],"
                      "\"/horizon_s\":[1,2,3,4,5,6,7,8,9,10]}}";
    CHECK(expand(ten, NULL, &sw, &errors) == MYO_OK && sw.n_variants == 100);
    myo_sweep_deinit(&sw);
    /* a grid whose product overflows an int is refused before anything is built */
    char big[4096];
    size_t n = (size_t)snprintf(big, sizeof big, "{\"base\":%s,\"grid\":{", BASE);
    for (int a = 0; a < 8; a++)
        n += (size_t)snprintf(big + n, sizeof big - n, "%s\"/x%d\":[1,2,3,4,5,6,7,8,9,10,11,12]",
                              a ? "," : "", a);
    snprintf(big + n, sizeof big - n, "}}");
    CHECK(expand(big, NULL, &sw, &errors) == MYO_E_LIMIT);
    CHECK(strcmp(errors.items[0].pointer, "/grid") == 0);
    /* a configured limit; the variants list alone too long is /variants */
    struct myo_sweep_settings set;
    myo_sweep_settings_default(&set);
    CHECK(set.max_variants == MYO_SWEEP_VARIANTS_DEFAULT && set.limits == NULL);
    set.max_variants = 5;
    const char *doc = "{\"base\":" BASE ",\"variants\":[{},{}],\"grid\":{\"/horizon_s\":[1,2,3]}}";
    CHECK(expand(doc, &set, &sw, &errors) == MYO_E_LIMIT);
    CHECK(strcmp(errors.items[0].pointer, "/grid") == 0);
    CHECK(strstr(errors.items[0].message, "6 variants (2 variants x 3)") != NULL);
    set.max_variants = 1;
    CHECK(expand(doc, &set, &sw, &errors) == MYO_E_LIMIT);
    CHECK(strcmp(errors.items[0].pointer, "/variants") == 0);
    set.max_variants = 6;
    CHECK(expand(doc, &set, &sw, &errors) == MYO_OK && sw.n_variants == 6);
    myo_sweep_deinit(&sw);
    /* the ceiling is not configurable past */
    set.max_variants = MYO_SWEEP_VARIANTS_CEILING + 1;
    CHECK(expand(doc, &set, &sw, &errors) == MYO_E_INTERNAL);
    set.max_variants = MYO_SWEEP_VARIANTS_CEILING;
    CHECK(expand(doc, &set, &sw, &errors) == MYO_OK);
    myo_sweep_deinit(&sw);
    /* a base larger than any request: refused once, at /base */
    {
        size_t cap = 16 * 4200, k = 0;
        char *huge = malloc(cap);
        CHECK(huge != NULL);
        if (huge != NULL) {
            k += (size_t)snprintf(huge, cap, "{\"grid\":{\"/horizon_s\":[1,2]},\"base\":{\"x\":[0");
            for (int i = 0; i < 4200; i++)
                k += (size_t)snprintf(huge + k, cap - k, ",0");
            snprintf(huge + k, cap - k, "]}}");
            check_error(huge, MYO_E_LIMIT, "/base", "4203 JSON values");
            free(huge);
        }
    }
    /* more than 16 pointers in one variant */
    n = (size_t)snprintf(big, sizeof big, "{\"base\":%s,\"variants\":[{", BASE);
    for (int a = 0; a < MYO_SWEEP_AXES_MAX + 1; a++)
        n += (size_t)snprintf(big + n, sizeof big - n, "%s\"/x%d\":1", a ? "," : "", a);
    snprintf(big + n, sizeof big - n, "}]}");
    check_error(big, MYO_E_LIMIT, "/variants/0", "at most 16");
}

#define RESULT                                                                                     \
    "{\"solver\":{\"status\":\"optimal\",\"message\":\"converged\",\"iterations\":175,"            \
    "\"objective\":0.0791,\"wall_time_s\":1.25},\"time_s\":[0,1],"                                 \
    "\"indices\":{\"exponent\":3,\"fatigue_s\":0.07912345678901234,\"activation_s\":18.178,"       \
    "\"per_muscle\":[]},\"endurance_s\":null,\"static_endurance_s\":22.99,"                        \
    "\"verification\":{\"max_moment_residual_nm\":1e-07,\"max_relative_moment_error\":"            \
    "2.5e-09,\"passed\":true}}"

static void test_rows(void)
{
    struct myo_error err;
    const char *variant = "{\"/objective/kind\":\"fatigue\"}";
    char *row = myo_sweep_encode_row(3, variant, RESULT, strlen(RESULT), &err);
    const char *want =
        "{\"index\":3,\"variant\":{\"/objective/kind\":\"fatigue\"},\"status\":\"optimal\","
        "\"message\":\"converged\",\"iterations\":175,\"indices\":{\"exponent\":3,"
        "\"fatigue_s\":0.07912345678901234,\"activation_s\":18.178},\"objective_value\":0.0791,"
        "\"endurance_s\":null,\"static_endurance_s\":22.99,\"max_moment_residual_nm\":1e-07,"
        "\"max_relative_moment_error\":2.5e-09,\"passed\":true,\"wall_time_s\":1.25}";
    CHECK(row != NULL && strcmp(row, want) == 0);
    if (row != NULL && strcmp(row, want) != 0)
        fprintf(stderr, "row: %s\n", row);
    /* not a result */
    CHECK(myo_sweep_encode_row(0, variant, "{\"solver\":{}}", 13, &err) == NULL);
    CHECK(err.code == MYO_E_INVALID && strstr(err.message, "status") != NULL);
    CHECK(myo_sweep_encode_row(0, variant, "nope", 4, &err) == NULL);

    char *failed = myo_sweep_encode_failed_row(4, "{\"/horizon_s\":5}", "error",
                                               "the worker died, \"signal 9\"", 0.5);
    CHECK(failed != NULL && strstr(failed, "\"status\":\"error\"") != NULL &&
          strstr(failed, "\"indices\":null") != NULL &&
          strstr(failed, "\"wall_time_s\":0.5}") != NULL);
    char *rows[2] = {row, failed};
    char *summary = myo_sweep_encode_summary(2, rows);
    CHECK(summary != NULL && strncmp(summary, "{\"variants\":2,\"rows\":[{\"index\":3,", 33) == 0);
    char *csv = summary != NULL ? myo_sweep_summary_csv(summary, strlen(summary), &err) : NULL;
    const char *want_csv =
        "index,/objective/kind,/horizon_s,status,iterations,fatigue_s [s],activation_s [s],"
        "objective_value,endurance_s [s],static_endurance_s [s],max_moment_residual_nm [N m],"
        "max_relative_moment_error [1],passed,wall_time_s [s],message\n"
        "3,fatigue,,optimal,175,0.07912345678901234,18.178,0.0791,,22.99,1e-07,2.5e-09,true,"
        "1.25,converged\n"
        "4,,5,error,,,,,,,,,,0.5,\"the worker died, \"\"signal 9\"\"\"\n";
    CHECK(csv != NULL && strcmp(csv, want_csv) == 0);
    if (csv != NULL && strcmp(csv, want_csv) != 0)
        fprintf(stderr, "csv:\n%s", csv);
    CHECK(myo_sweep_summary_csv("{}", 2, &err) == NULL);
    free(csv);
    free(summary);
    free(row);
    free(failed);
}

/* The service's plan (sweep_plan.c): every variant's canonical request, read back byte for
 * byte; plans that are not plans refused; rows naming their job, and the CSV's job column. */
static void test_plan(void)
{
    const char *doc = "{\"base\":" BASE ",\"variants\":[{\"/objective/kind\":\"fatigue\"},"
                      "{\"/solver/time_limit_s\":500}],\"grid\":{\"/load/weight_n\":[80,90]}}";
    char *plan = NULL;
    size_t plan_len = 0;
    double limit = 0;
    struct myo_error_list errors;
    CHECK(myo_sweep_plan(doc, strlen(doc), NULL, 120, &plan, &plan_len, &limit, &errors) == MYO_OK);
    CHECK(plan != NULL && myo_sweep_plan_is(plan, plan_len) && strlen(plan) == plan_len);
    CHECK(limit == 120); /* 500 capped at 120; the others keep the default 60 */
    struct myo_sweep_plan p;
    CHECK(plan != NULL && myo_sweep_plan_decode(plan, plan_len, &p) == MYO_OK && p.n == 4);
    struct myo_sweep sw;
    CHECK(expand(doc, NULL, &sw, &errors) == MYO_OK && sw.n_variants == 4);
    for (int k = 0; k < p.n && k < sw.n_variants; k++) {
        CHECK(strcmp(p.items[k].variant, sw.variants[k].variant) == 0);
        CHECK(p.items[k].time_limit_s == (k >= 2 ? 120 : 60));
        /* the canonical form of the variant's request, as POST /v1/jobs would store it */
        CHECK(decode_variant(&sw, k));
        if (k >= 2)
            pb.solver.time_limit_s = 120;
        struct myo_error err;
        char *canon = myo_codec_encode_request(&pb, &err);
        CHECK(canon != NULL && strcmp(canon, p.items[k].request) == 0 &&
              p.items[k].request_len == strlen(canon));
        free(canon);
    }
    myo_sweep_deinit(&sw);
    myo_sweep_plan_deinit(&p);
    CHECK(p.items == NULL && p.n == 0);
    /* not plans: a request, a plan cut short, an entry without its request, an empty list */
    const char *bad[] = {
        BASE, "{\"sweep\":[{\"variant\":\"{}\"",
        ("{\"sweep\":[{\"variant\":\"{}\","
         "\"time_limit_s\":1}]}"),
        "{\"sweep\":[]}",
        "{\"sweep\":[{\"variant\":\"{}\",\"time_limit_s\":-1,\"request\":\"{}\"}]}"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        CHECK(myo_sweep_plan_decode(bad[i], strlen(bad[i]), &p) != MYO_OK);
        CHECK(p.items == NULL && p.n == 0);
    }
    /* a bad variant: no plan, the expansion's pointer */
    const char *bad_doc = "{\"base\":" BASE ",\"variants\":[{\"/load/weight_n\":-5}]}";
    char *none = NULL;
    CHECK(myo_sweep_plan(bad_doc, strlen(bad_doc), NULL, 120, &none, &plan_len, &limit, &errors) ==
          MYO_E_INVALID);
    CHECK(none == NULL && errors.count >= 1 &&
          strcmp(errors.items[0].pointer, "/variants/0/~1load~1weight_n") == 0);
    free(plan);

    /* a row with its job: "job" after the index, and a CSV column after index */
    struct myo_error err;
    char *row = myo_sweep_encode_failed_row(7, "{\"/horizon_s\":5}", "cancelled", "x", 0);
    char *named = myo_sweep_row_with_job(row, "0123456789abcdef0123456789abcdef");
    CHECK(named != NULL && strncmp(named,
                                   "{\"index\":7,\"job\":\"0123456789abcdef0123456789abcdef\","
                                   "\"variant\":{",
                                   63) == 0);
    CHECK(myo_sweep_row_with_job("{\"variant\":{}}", "x") == NULL);
    char *rows[1] = {named};
    char *summary = myo_sweep_encode_summary(1, rows);
    char *csv = summary != NULL ? myo_sweep_summary_csv(summary, strlen(summary), &err) : NULL;
    CHECK(csv != NULL && strncmp(csv, "index,job,/horizon_s,status,", 28) == 0 &&
          strstr(csv, "\n7,0123456789abcdef0123456789abcdef,5,cancelled,") != NULL);
    free(csv);
    free(summary);
    free(named);
    free(row);
}

int main(void)
{
    test_grid_order();
    test_variants_times_grid();
    test_neighbours();
    test_posture_errors();
    test_members_created();
    test_escaping();
    test_bad_pointers();
    test_bad_values();
    test_structure();
    test_limits();
    test_rows();
    test_plan();
    CHECK_DONE();
}
