/* src/transcribe/collocation.h — the default transcription: exact hold discretization.
 *
 * DESIGN: the unknowns are the fibre states (Ma, Mf) of every muscle at every node and the
 * drive C of eq. (7) of every muscle over every interval, scaled as s = C / Ld. With C held,
 * eqs. (4)-(6) integrate in closed form, so the dynamics rows are linear and exact: no
 * discretization error between nodes. The non-smooth eq. (7) disappears: every value of C in
 * [-Lr Ma, Ld Mr] is produced by exactly one excitation u in [0, 1 - Mf], namely
 * u = Ma + C / L, so the branches of eq. (7) become the linear path constraints
 * -Lr/Ld Ma <= s <= 1 - Ma - Mf, enforced at the end of every interval (where they bind: Mr
 * falls while C > 0 and Ma falls while C < 0). The moment balance eq. (14) is an equality at
 * every node; with two or more muscles the moment at every interval midpoint (whose state is
 * again linear in the unknowns) must stay within solver.moment_band of the demand. Between
 * nodes the moment is close to a parabola in t, so that band bounds the continuous-time error
 * where the muscles switch; an equality there would be nearly dependent on the node rows
 * (it would force sum_i gain_i a''(Ma_i) C_i^2 = 0) and make the KKT system degenerate.
 * A muscle's stimulation limit (max_excitation U in (0, 1)) adds two linear rows per interval,
 * s_k + Ma_k <= U and s_k + Ma_k+1 <= U, with the bounds Ma_k <= U: exactly u(t) <= U, since
 * u is monotone within an interval (collocation.c, "the stimulation limit rows").
 * With a task profile (docs/model.md §1) the grid has a node at every load step; the moment
 * rows take the demand of the phase (at a step, the one that ends there unless it is a rest),
 * a rest's rows are free (-inf, inf: the muscles free), and a transition's midpoints lie
 * between its two demands; every other row is unchanged.
 * Objectives use Simpson's rule on node and midpoint states. The optimizer sees the path rows
 * as bounds, through a linear change of variables (collocation.c, "the reparametrization"):
 * myo_colloc_nlp() and pack/unpack work in those variables. Built once per grid; evaluation
 * callbacks do not allocate.
 */
#ifndef MYO_TRANSCRIBE_COLLOCATION_H
#define MYO_TRANSCRIBE_COLLOCATION_H

#include <stdbool.h>

#include "model/trajectory.h"
#include "myoshare/problem.h"
#include "nlp.h"

struct myo_colloc;

/** Builds the transcription on traj's grid (traj->t; traj is only read). problem and grid
 *  are borrowed and must outlive the transcription.
 *  With shortfall_discount_s > 0 the objective is replaced by the discounted moment shortfall:
 *  a slack sigma_k >= 0 (relative to the demand) is added to every node's moment row and
 *  sum_k w_k exp(-t_k / shortfall_discount_s) sigma_k / horizon is minimised. That problem is
 *  always feasible; its optimum says how long the load can be held (sigma stays 0 until then)
 *  and, when it is 0 throughout, is a feasible starting point for the real objective.
 *  With midpoint_band false the midpoint band rows are left out: a relaxation, whose solution
 *  solves the full transcription when every midpoint is inside the band after all
 *  (myo_colloc_midpoint_excess() <= 0), the left-out rows being inactive there. */
enum myo_status myo_colloc_new(const struct myo_problem *problem, const struct myo_traj *grid,
                               double shortfall_discount_s, bool midpoint_band,
                               struct myo_colloc **out, struct myo_error *err);
/** The same transcription with a free final time, for the longest hold: the variable T (after
 *  the states) scales the grid of traj, h_k = (t_k+1 - t_k) T / t_N, and the objective is
 *  -T / t_N (plus the regularization); T in [0.05 t_N, t_max]. The dynamics and midpoint rows
 *  are then nonlinear in T (their maps are exponentials of h_k; derivatives exact,
 *  myo_hold_map_dh()). From rest or a given state the ramp [0, ramp_s] keeps its nodes (those
 *  of myo_traj_problem_grid()) and only the intervals after it scale:
 *  h_k = (t_k+1 - t_k) (T - ramp_s) / (t_N - ramp_s). unpack() writes the grid into traj->t.
 * Objective endurance (solve.c). */
enum myo_status myo_colloc_new_free_time(const struct myo_problem *problem,
                                         const struct myo_traj *grid, double t_max,
                                         struct myo_colloc **out, struct myo_error *err);
/** The free final time with the grid fixed up to the node t_fixed (a node of traj): only the
 *  intervals after it scale, h_k = (t_k+1 - t_k) (T - t_fixed) / (t_N - t_fixed), T in
 *  [t_fixed + 0.05 (t_N - t_fixed), t_max]. Objective endurance with a task profile: the tail is
 *  the last phase held, whose demand is constant (solve.c). */
enum myo_status myo_colloc_new_free_tail(const struct myo_problem *problem,
                                         const struct myo_traj *grid, double t_fixed, double t_max,
                                         struct myo_colloc **out, struct myo_error *err);
void myo_colloc_free(struct myo_colloc *colloc);

const struct myo_nlp *myo_colloc_nlp(const struct myo_colloc *colloc);

/** Trajectory (on the same grid) to NLP variables, and back. */
void myo_colloc_pack(const struct myo_colloc *colloc, const struct myo_traj *traj, double *x);
void myo_colloc_unpack(const struct myo_colloc *colloc, const double *x, struct myo_traj *traj);

/** Shortfall mode: sets the slacks of x to the moment gap of traj (used by pack). */
void myo_colloc_fill_shortfall(const struct myo_colloc *colloc, double *x,
                               const struct myo_traj *traj);

/** How far the moment at the interval midpoints of x leaves the midpoint band, relative to the
 *  demand: max_k |moment - demand| - band, over the midpoints (negative when all are inside;
 *  -band with fewer than two muscles, where there is no band). Whether or not the rows are in
 *  the transcription. */
double myo_colloc_midpoint_excess(const struct myo_colloc *colloc, const double *x);

/** Shortfall mode: the slack at node k (relative to the demand), 0 otherwise. */
double myo_colloc_shortfall(const struct myo_colloc *colloc, const double *x, int k);

#endif
