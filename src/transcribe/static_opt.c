/* src/transcribe/static_opt.c — the static-optimization strategy (see static_opt.h). */
#include "static_opt.h"

#include <math.h>
#include <stdbool.h>
#include <stddef.h>

#include "model/model.h"

double myo_static_allocate(const struct myo_problem *problem, const double *mf,
                           const double *ma_cap, double demand, double *ma)
{
    int n = problem->n_muscles, p = problem->objective.exponent;
    double g[MYO_MUSCLES_MAX], amax[MYO_MUSCLES_MAX], top[MYO_MUSCLES_MAX], capacity = 0.0;
    for (int i = 0; i < n; i++) {
        const struct myo_muscle *m = &problem->muscles[i];
        top[i] = ma_cap != NULL ? fmin(1.0 - mf[i], ma_cap[i]) : 1.0 - mf[i];
        g[i] = myo_model_moment_gain(m) * (1.0 - mf[i]);
        amax[i] = myo_model_activation(&m->recruitment, top[i], NULL, NULL);
        capacity += g[i] * amax[i];
    }
    double margin = capacity - demand;
    if (margin <= 0.0 || demand <= 0.0) {
        for (int i = 0; i < n; i++)
            ma[i] = demand <= 0.0 ? 0.0 : top[i];
        return margin;
    }
    /* KKT of eq. (9): p a_i^(p-1) = lambda g_i, so a_i = (mu g_i)^(1/(p-1)) clipped to amax_i;
     * the produced moment grows monotonically with mu: bisect on log(mu). */
    double inv = 1.0 / (double)(p - 1), lo = -80.0, hi = 80.0;
    for (int it = 0; it < 200 && hi - lo > 1e-13; it++) {
        double mid = 0.5 * (lo + hi), mu = exp(mid), moment = 0.0;
        for (int i = 0; i < n; i++)
            moment += g[i] * fmin(amax[i], pow(mu * g[i], inv));
        if (moment < demand)
            lo = mid;
        else
            hi = mid;
    }
    double mu = exp(0.5 * (lo + hi));
    for (int i = 0; i < n; i++) {
        double a = fmin(amax[i], pow(mu * g[i], inv));
        ma[i] = fmin(myo_model_activation_inverse(&problem->muscles[i].recruitment, a), top[i]);
    }
    return margin;
}

/* The largest drive over an interval of length h (map) from Ma = ma0 that keeps the excitation
 * u = Ma + C / Ld within the muscle's limit umax (for C >= 0, u(t) is monotone in the interval:
 * its ends bound it, u(0) = ma0 + C / Ld and u(h) = aa ma0 + (ac + 1 / Ld) C). Never below 0
 * while ma0 <= umax, which the limit itself keeps (Ma cannot rise above u). */
static double limited_drive(const struct myo_fatigue_params *fp, const struct myo_hold_map *map,
                            double ma0, double umax)
{
    double c = fp->ld * (umax - ma0);
    return fmax(0.0, fmin(c, (umax - map->aa * ma0) / (map->ac + 1.0 / fp->ld)));
}

void myo_static_strategy(const struct myo_problem *problem, struct myo_traj *traj,
                         double *endurance_s)
{
    int n = traj->n;
    double mf_next[MYO_MUSCLES_MAX], target[MYO_MUSCLES_MAX];
    /* stimulation limits (muscle max_excitation < 1): the largest Ma each muscle can reach at
     * the next node and the largest drive that keeps u within its limit; unlimited muscles
     * keep the bounds of eq. (7) alone */
    double ma_cap[MYO_MUSCLES_MAX], c_cap[MYO_MUSCLES_MAX];
    bool limited = false;
    double prev_margin = 0.0;
    *endurance_s = -1.0;

    for (int i = 0; i < n; i++) {
        traj->mf[i] = 0.0;
        ma_cap[i] = problem->muscles[i].max_excitation;
        c_cap[i] = INFINITY;
        limited = limited || ma_cap[i] < 1.0;
    }
    if (problem->initial_state.kind == MYO_INITIAL_REST) {
        for (int i = 0; i < n; i++)
            traj->ma[i] = 0.0;
        prev_margin = 1.0;
    } else if (problem->initial_state.kind == MYO_INITIAL_GIVEN) {
        /* the state is given; the demand starts from the moment it produces */
        double unused[MYO_MUSCLES_MAX];
        for (int i = 0; i < n; i++) {
            traj->ma[i] = problem->initial_state.ma[i];
            traj->mf[i] = problem->initial_state.mf[i];
        }
        prev_margin = myo_static_allocate(problem, traj->mf, limited ? ma_cap : NULL,
                                          myo_demand_at(problem, 0.0), unused);
        if (prev_margin < 0.0)
            *endurance_s = 0.0;
    } else {
        prev_margin = myo_static_allocate(problem, traj->mf, limited ? ma_cap : NULL,
                                          myo_demand_at(problem, 0.0), traj->ma);
        if (prev_margin < 0.0)
            *endurance_s = 0.0;
    }
    for (int k = 0; k < traj->intervals; k++) {
        double h = traj->t[k + 1] - traj->t[k], t1 = traj->t[k + 1];
        double margin = 0.0;
        for (int i = 0; i < n; i++) {
            traj->drive[k * n + i] = 0.0;
            const struct myo_muscle *m = &problem->muscles[i];
            if (m->max_excitation >= 1.0)
                continue;
            struct myo_hold_map map;
            myo_hold_map_compute(&m->fatigue, h, &map);
            double ma0 = traj->ma[k * n + i], mr0 = 1.0 - ma0 - traj->mf[k * n + i];
            c_cap[i] = fmin(limited_drive(&m->fatigue, &map, ma0, m->max_excitation),
                            m->fatigue.ld * fmax(mr0, 0.0));
            ma_cap[i] = map.aa * ma0 + map.ac * c_cap[i];
        }
        /* the target at t_k+1 depends on Mf(t_k+1), which depends (weakly) on the drive:
         * a few fixed-point passes settle it to round-off */
        for (int pass = 0; pass < 4; pass++) {
            for (int i = 0; i < n; i++) {
                struct myo_hold_map map;
                myo_hold_map_compute(&problem->muscles[i].fatigue, h, &map);
                mf_next[i] = map.fa * traj->ma[k * n + i] + map.ff * traj->mf[k * n + i] +
                             map.fc * traj->drive[k * n + i];
            }
            margin = myo_static_allocate(problem, mf_next, limited ? ma_cap : NULL,
                                         myo_demand_at(problem, t1), target);
            for (int i = 0; i < n; i++) {
                const struct myo_fatigue_params *fp = &problem->muscles[i].fatigue;
                struct myo_hold_map map;
                myo_hold_map_compute(fp, h, &map);
                double ma0 = traj->ma[k * n + i], mr0 = 1.0 - ma0 - traj->mf[k * n + i];
                double c = (target[i] - map.aa * ma0) / map.ac;
                /* eq. (7) bounds the drive: C <= Ld Mr (all rested fibres), C >= -Lr Ma, and
                 * that at the end of the interval too, where u = Ma(h) + C / Lr is smallest
                 * (u >= 0: C >= -Lr aa Ma0 / (1 + Lr ac), the collocation's path row); it binds
                 * where the demand falls faster than the muscles relax (a rest phase) */
                c = fmin(c, fp->ld * fmax(mr0, 0.0));
                /* ... and C <= Ld Mr at the end of the interval too, where Mr is smallest while C
                 * > 0 (u <= 1 - Mf: the collocation's path row s <= 1 - Ma_k+1 - Mf_k+1); it
                 * binds where the load is taken up in one interval (after a rest) */
                double mf0 = traj->mf[k * n + i];
                c = fmin(c, fmax(0.0, (1.0 - (map.aa + map.fa) * ma0 - map.ff * mf0) /
                                          (1.0 / fp->ld + map.ac + map.fc)));
                c = fmin(c, c_cap[i]); /* the stimulation limit */
                c = fmax(c, -fp->lr * map.aa * ma0 / (1.0 + fp->lr * map.ac));
                traj->drive[k * n + i] = c;
            }
        }
        for (int i = 0; i < n; i++) {
            struct myo_hold_map map;
            myo_hold_map_compute(&problem->muscles[i].fatigue, h, &map);
            double ma0 = traj->ma[k * n + i], c = traj->drive[k * n + i];
            traj->ma[(k + 1) * n + i] = map.aa * ma0 + map.ac * c;
            traj->mf[(k + 1) * n + i] = map.fa * ma0 + map.ff * traj->mf[k * n + i] + map.fc * c;
        }
        if (margin < 0.0 && *endurance_s < 0.0) {
            /* the capacity margin crosses zero between the nodes: interpolate */
            double f = prev_margin > 0.0 ? prev_margin / (prev_margin - margin) : 0.0;
            *endurance_s = traj->t[k] + f * h;
        }
        prev_margin = margin;
    }
}
