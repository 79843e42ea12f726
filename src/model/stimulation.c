/* src/model/stimulation.c — stimulation schedules: the plan's excitations as the pulse widths
 * or currents a stimulator sends at its update rate (see myoshare/result.h).
 *
 * DESIGN: the excitation is sampled, not averaged: the plan's u(t) at each update instant
 * j / rate, read from the same signal the result's samples come from (the caller's callback:
 * the collocation's held drive or the Fourier series), and mapped linearly between the
 * channel's threshold and saturation (docs/model.md, "Stimulation schedules"). No I/O.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "myoshare/result.h"

double myo_stimulation_value(const struct myo_stimulation *stim, double u)
{
    if (!(u > MYO_STIM_OFF_MAX))
        return 0.0; /* no pulse (also for a NaN, which the verification reports) */
    if (u > 1.0)
        u = 1.0;
    return stim->threshold + u * (stim->saturation - stim->threshold);
}

int myo_stimulation_times(double rate_hz, double end_s, double *times)
{
    if (!(rate_hz > 0.0) || !(end_s >= 0.0))
        return 0;
    /* the 1e-9 keeps an instant that rounding puts a hair past the end (end_s a multiple of
     * the period) */
    double last = floor(end_s * rate_hz * (1.0 + 1e-9));
    if (last > (double)(1 << 30))
        last = (double)(1 << 30); /* validation keeps far below this (the output limits) */
    int count = (int)last + 1;
    if (times != NULL)
        for (int j = 0; j < count; j++)
            times[j] = (double)j / rate_hz;
    return count;
}

enum myo_status myo_result_fill_stimulation(const struct myo_problem *problem, double end_s,
                                            myo_excitation_fn excitation, void *ctx,
                                            struct myo_result *result, struct myo_error *err)
{
    struct myo_stimulation_set *set = &result->stimulation;
    int n = problem->n_muscles, nc = 0;
    set->rate_hz = problem->output.stimulation_rate_hz;
    for (int i = 0; i < n; i++)
        nc += problem->muscles[i].stimulation.enabled ? 1 : 0;
    if (nc == 0)
        return MYO_OK;
    int count = myo_stimulation_times(set->rate_hz, end_s, NULL);
    size_t bytes = sizeof(double) * (size_t)(count > 0 ? count : 1);
    set->n_samples = count;
    set->time_s = malloc(bytes);
    if (set->time_s == NULL)
        goto nomem;
    myo_stimulation_times(set->rate_hz, end_s, set->time_s);
    for (int i = 0; i < n; i++) {
        const struct myo_stimulation *st = &problem->muscles[i].stimulation;
        if (!st->enabled)
            continue;
        struct myo_channel_schedule *ch = &set->channels[set->n_channels++];
        memcpy(ch->channel, st->channel, sizeof ch->channel);
        ch->channel_is_number = st->channel_is_number;
        ch->muscle = i;
        ch->frequency_hz = st->frequency_hz;
        ch->quantity = st->quantity;
        ch->excitation = malloc(bytes);
        ch->value = malloc(bytes);
        if (ch->excitation == NULL || ch->value == NULL)
            goto nomem;
    }
    double u[MYO_MUSCLES_MAX];
    for (int j = 0; j < count; j++) {
        excitation(ctx, set->time_s[j], u);
        for (int c = 0; c < set->n_channels; c++) {
            struct myo_channel_schedule *ch = &set->channels[c];
            double x = u[ch->muscle];
            x = x < 0.0 ? 0.0 : (x > 1.0 ? 1.0 : x);
            ch->excitation[j] = x;
            ch->value[j] = myo_stimulation_value(&problem->muscles[ch->muscle].stimulation, x);
        }
    }
    return MYO_OK;
nomem:
    return myo_error_set(err, MYO_E_NOMEM, "", "no memory for %d stimulation samples", count);
}
