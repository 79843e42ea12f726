/* src/model/result.c — result lifetime and outcome strings (see myoshare/result.h). */
#include "myoshare/result.h"

#include <stdlib.h>
#include <string.h>

const char *myo_outcome_str(enum myo_outcome outcome)
{
    switch (outcome) {
#define MYO_X_CASE(name, text)                                                                     \
    case name:                                                                                     \
        return text;
        MYO_OUTCOME_LIST(MYO_X_CASE)
#undef MYO_X_CASE
    }
    return "error";
}

void myo_result_init(struct myo_result *result)
{
    memset(result, 0, sizeof *result);
}

void myo_result_deinit(struct myo_result *result)
{
    if (result == NULL)
        return;
    free(result->time_s);
    free(result->moment_residual_nm);
    for (int i = 0; i < MYO_MUSCLES_MAX; i++) {
        struct myo_muscle_series *s = &result->muscles[i];
        free(s->excitation);
        free(s->active);
        free(s->resting);
        free(s->fatigued);
        free(s->activation);
        free(s->force_n);
    }
    free(result->stimulation.time_s);
    for (int c = 0; c < MYO_MUSCLES_MAX; c++) {
        free(result->stimulation.channels[c].excitation);
        free(result->stimulation.channels[c].value);
    }
    memset(result, 0, sizeof *result);
}
