/* src/linalg/frontal.c — frontal LDL^T with threshold pivoting (see frontal.h).
 *
 * Layout of the arrays between the calls (all offsets in elements):
 *   keep[0..n)   the order: keep[j] is the variable assembled j-th, eliminated then unless it
 *                must wait; the analysis's, then the pivot order of the last factorization
 *   keep[n..2n)  its inverse, the position of every variable
 *   keep[2n]     the capacity of the dense front (grown when delayed pivots overflow it)
 *   keep[2n+1]   0, or the least degree of a hub when the order is the hub order (hub_order())
 *   keep[2n+2]   the hub order: the narrowest front of a factorization whose order was adopted
 *   iw[0..4)     FACTOR_MAGIC, the number of pivots, the end of the int records, of the doubles
 *   iw[4..)      one record per pivot: type (1 or 2), rows, p, q (2x2 only), the rows' variables,
 *                then the record's start in iw and in a (so that the solve can walk back)
 *   a[0..)       per pivot: 1/d and L's column, or the inverse 2x2 block and L's two columns
 * During the factorization the input values are first sorted by the step that assembles them
 * into the top of a (below them the dense front, column-major, its lower triangle only, two
 * gathered columns, and the hub order's child front) and their row indices into the top of
 * iw, with the fronts' bookkeeping.
 */
#include "frontal.h"

#include <math.h>
#include <stdbool.h>
#include <string.h>

enum { FACTOR_MAGIC = 0x6d796f46, HEADER = 4, SPARSE_RATIO = 8 };

size_t myo_frontal_analyse_work(int n, int nz)
{
    /* adjacency pointers and lists; degree, queue, mark, first touch, distance, priority,
     * status and a second order, per vertex; the hub order's keys and counts */
    return (size_t)n + 1 + 2 * (size_t)nz + 8 * (size_t)n + 2 * ((size_t)n + 1);
}

static int front_capacity(int max_front)
{
    int cap = max_front + 16 + max_front / 4;
    return cap > MYO_FRONTAL_MAX_FRONT ? MYO_FRONTAL_MAX_FRONT : cap;
}

/* the fixed parts of a factorization's arrays, at their top: in a the sorted values, the
 * dense front and two gathered columns; in iw the sorted rows, the steps' starts, the slots,
 * the pivot order, and per slot its variable, the candidates and a scratch row list */
static size_t fixed_doubles(int nz, int cap)
{
    /* the main front and a muscle's (the hub order's child front) */
    return (size_t)nz + 2 * (size_t)cap * (size_t)cap + 2 * (size_t)cap;
}

static size_t fixed_ints(int n, int nz, int cap)
{
    /* and for the child front its slots, variables and candidates, and the components */
    return (size_t)nz + 6 * (size_t)n + 1 + 5 * (size_t)cap;
}

/* the sizes a factorization needs with front capacity cap and the given factor estimate */
static void needs(int n, int nz, int cap, size_t entries, size_t pivots,
                  struct myo_frontal_info *info)
{
    /* the records grow from the bottom over the input values, which must not meet the sorted
     * copy at the top */
    size_t records = entries + 3 * pivots;
    info->need_doubles = fixed_doubles(nz, cap) + (records > (size_t)nz ? records : (size_t)nz);
    info->need_ints = HEADER + entries + 6 * pivots + fixed_ints(n, nz, cap);
}

/* Breadth-first search from root over the unvisited part of the graph; returns the number of
 * vertices reached, leaves them in queue[0..) in visiting order (neighbours by increasing
 * degree when sort is set) and the depth of the last level in *depth. Marks with stamp. */
static int bfs(int root, const int *ptr, const int *adj, const int *deg, int *mark, int stamp,
               int *queue, bool sort, int *depth, int *last_level)
{
    int head = 0, tail = 0, level_start = 0, level_end = 1, d = 0;
    queue[tail++] = root;
    mark[root] = stamp;
    while (head < tail) {
        int v = queue[head++];
        int first = tail;
        for (int k = ptr[v]; k < ptr[v + 1]; k++) {
            int w = adj[k];
            if (mark[w] != stamp && mark[w] >= 0) {
                mark[w] = stamp;
                queue[tail++] = w;
            }
        }
        if (sort) /* insertion sort of the new neighbours by degree: lists are short */
            for (int i = first + 1; i < tail; i++) {
                int w = queue[i], j = i;
                while (j > first && deg[queue[j - 1]] > deg[w]) {
                    queue[j] = queue[j - 1];
                    j--;
                }
                queue[j] = w;
            }
        if (head == level_end && head < tail) {
            d++;
            level_start = level_end;
            level_end = tail;
        }
    }
    *depth = d;
    *last_level = level_start;
    return tail;
}

/* Sloan's ordering of one connected component (S. W. Sloan, "An algorithm for profile and
 * wavefront reduction of sparse matrices", IJNME 23, 1986), from start to the far end: the
 * next vertex is the candidate of highest priority W1 dist(v, end) - W2 (its degree into the
 * unnumbered part + 1), which keeps the front (the vertices touched, not yet numbered) small.
 * dist holds the distances to end; status 0 inactive, 1 touched, 2 adjacent to the front's
 * numbered part (active), 3 numbered. Returns the count appended to order. */
static int sloan(int start, const int *ptr, const int *adj, const int *deg, const int *dist,
                 int *prio, int *status, int *cand, int *order)
{
    enum { W1 = 2, W2 = 1 };
    int ncand = 0, count = 0;
    /* every vertex of the component is reached from start: initialize as they are touched */
    prio[start] = W1 * dist[start] - W2 * (deg[start] + 1);
    status[start] = 1;
    cand[ncand++] = start;
    while (ncand > 0) {
        int best = 0;
        for (int c = 1; c < ncand; c++)
            if (prio[cand[c]] > prio[cand[best]])
                best = c;
        int v = cand[best];
        cand[best] = cand[--ncand];
        if (status[v] == 1)
            for (int k = ptr[v]; k < ptr[v + 1]; k++) {
                int w = adj[k];
                if (status[w] == 0) {
                    prio[w] = W1 * dist[w] - W2 * (deg[w] + 1);
                    status[w] = 1;
                    cand[ncand++] = w;
                }
                prio[w] += W2;
            }
        status[v] = 3;
        order[count++] = v;
        for (int k = ptr[v]; k < ptr[v + 1]; k++) {
            int w = adj[k];
            if (status[w] != 1)
                continue;
            status[w] = 2;
            prio[w] += W2;
            for (int m = ptr[w]; m < ptr[w + 1]; m++) {
                int x = adj[m];
                if (status[x] == 3)
                    continue;
                if (status[x] == 0) {
                    prio[x] = W1 * dist[x] - W2 * (deg[x] + 1);
                    status[x] = 1;
                    cand[ncand++] = x;
                }
                prio[x] += W2;
            }
        }
    }
    return count;
}

/* The front of an order without delays: a variable is in it from the first step that touches
 * it, min(its position, its neighbours'), to its own step. Returns the work, sum of the
 * squared fronts; the largest front and the factor's entries in *max_front and *entries. */
static double profile(int n, const int *ptr, const int *adj, const int *pos, int *first, int *delta,
                      int *max_front, size_t *entries)
{
    for (int v = 0; v < n; v++) {
        first[v] = pos[v];
        for (int k = ptr[v]; k < ptr[v + 1]; k++)
            if (pos[adj[k]] < first[v])
                first[v] = pos[adj[k]];
    }
    for (int j = 0; j < n; j++)
        delta[j] = 0;
    for (int v = 0; v < n; v++)
        delta[first[v]]++;
    int front = 0;
    double work = 0.0;
    *max_front = 0;
    *entries = 0;
    for (int j = 0; j < n; j++) {
        front += delta[j];
        if (front > *max_front)
            *max_front = front;
        *entries += (size_t)(front - 1);
        work += (double)front * (double)front;
        front--; /* the variable of step j leaves */
    }
    return work;
}

/* The hub order. A collocation with many muscles couples the muscles' chains only through a
 * few rows per node, the moment rows (the hubs: vertices of high degree, each touching every
 * muscle at one node). An order along the chain (above) must carry the Schur complement on
 * every muscle's states from node to node, dense through the hubs eliminated behind it: a
 * front of about 3 per muscle and every pivot's column as wide, so a node costs ~ muscles^3.
 * Instead, the chain is cut into windows of WINDOW_HUBS hubs; in each, every muscle's part
 * is eliminated on its own (its columns hold that muscle's few states and the window's hubs,
 * not the other muscles'), then the window's hubs, then the states where the window meets
 * the previous one (its boundary, dense since the previous window's hubs went). The dense
 * work is done once per window instead of once per node: at 30 muscles, 200 intervals, 3.1e7
 * multiply-adds against 1.3e8 (bench_frontal; WINDOW_HUBS 16 / 24 / 32 / 48 / 80 gave 4.0 /
 * 3.4 / 3.1 / 3.5 / 5.6e7). The factorization eliminates each muscle's part in a front of its
 * own (the child front, myo_frontal_factor()): in the main front, which holds every muscle's
 * boundary states, each of its pivots would pay for gathering and searching a column of the
 * whole front (measured at 30 muscles: 25 against 21 ms per factorization, and in the solves
 * 1.3-1.8 times MUMPS's time per iteration against 0.8). The time coordinate is the position in the
 * chain order; a muscle's part is a connected component of the graph without the hubs. The order is
 * valid whatever the cut (every order is); the cut only sets the work. Returns false (order
 * unchanged) when there are too few hubs or they do not split the graph. */
/* at least HUB_MIN_PARTS parts of HUB_PART_SIZE vertices or more (not the hubs' slacks): with
 * fewer muscles the order along the grid is as cheap (10 muscles from rest, where node 0 has
 * no moment row and the hubs split the graph: 369 iterations in 4.35 s against 380 in 3.92 s) */
enum { WINDOW_HUBS = 32, HUB_MIN_PARTS = 16, HUB_PART_SIZE = 8, HUB_FRONT_SLACK = 4 };
static const double HUB_PIVOT_TOLERANCE = 1e-4;

static bool hub_order(int n, const int *ptr, const int *adj, const int *deg, int *keep,
                      int *hub_deg_out, int *win, int *comp, int *queue, int *key, int *list,
                      int *count, int *count2)
{
    /* hubs: the vertices of at least hub_deg neighbours, from 4 times the mean degree down
     * to 1.5 times it (and at least 16), the first that splits the graph: its largest part
     * without them less than half of it, in at least HUB_MIN_PARTS parts. (A moment row of a
     * node with fixed states, node 0
     * held, has fewer neighbours than the others, and joins all muscles if left in.) The
     * dense rows (ordered last already) stay where they are. */
    double mean = 0.0;
    for (int v = 0; v < n; v++)
        mean += deg[v];
    mean /= n > 0 ? n : 1;
    double dense_deg = 10.0 * sqrt((double)n);
    static const double factors[] = {4.0, 3.0, 2.5, 2.0, 1.5};
    int hubs = 0, sparse = n, hub_deg = 0;
    bool split = false;
    for (size_t f = 0; f < sizeof factors / sizeof factors[0] && !split; f++) {
        hub_deg = (int)ceil(factors[f] * mean);
        if (hub_deg < 16)
            hub_deg = 16;
        hubs = 0;
        sparse = n;
        for (int j = 0; j < n; j++) {
            int v = keep[j];
            bool dense = deg[v] >= 16 && deg[v] > dense_deg;
            if (dense) {
                if (j < sparse)
                    sparse = j; /* the dense rows are the tail of keep */
                win[v] = -2;
            } else if (deg[v] >= hub_deg) {
                win[v] = -1; /* a hub */
                hubs++;
            } else {
                win[v] = 0;
            }
        }
        if (hubs < 2 * WINDOW_HUBS)
            continue;
        /* components of the graph without hubs (and dense rows): one per muscle, plus the
         * slacks of the hubs' rows, each alone */
        int ncomp = 0;
        for (int v = 0; v < n; v++)
            comp[v] = -1;
        for (int s = 0; s < n; s++) {
            if (win[s] < 0 || comp[s] >= 0)
                continue;
            int head = 0, tail = 0;
            queue[tail++] = s;
            comp[s] = ncomp;
            while (head < tail) {
                int v = queue[head++];
                for (int k = ptr[v]; k < ptr[v + 1]; k++) {
                    int w = adj[k];
                    if (win[w] >= 0 && comp[w] < 0) {
                        comp[w] = ncomp;
                        queue[tail++] = w;
                    }
                }
            }
            ncomp++;
        }
        for (int c = 0; c < ncomp; c++)
            count[c] = 0;
        int largest = 0, nonhub = 0, parts = 0;
        for (int v = 0; v < n; v++)
            if (comp[v] >= 0) {
                nonhub++;
                if (++count[comp[v]] > largest)
                    largest = count[comp[v]];
                parts += count[comp[v]] == HUB_PART_SIZE;
            }
        split = 2 * largest < nonhub && parts >= HUB_MIN_PARTS;
    }
    *hub_deg_out = hub_deg;
    if (!split)
        return false;
    /* windows along the chain order: a vertex belongs to the window of the hubs before it */
    int seen = 0, nwin = (hubs + WINDOW_HUBS - 1) / WINDOW_HUBS;
    for (int j = 0; j < sparse; j++) {
        int v = keep[j];
        int w = seen / WINDOW_HUBS;
        if (w >= nwin)
            w = nwin - 1;
        if (win[v] == -1) {
            seen++;
            key[v] = 3 * w + 1;
        } else {
            win[v] = w;
        }
    }
    int ncomp = 0;
    for (int v = 0; v < n; v++)
        if (comp[v] + 1 > ncomp)
            ncomp = comp[v] + 1;
    /* the key of a non-hub: 3 w for the interior of window w, 3 w + 2 for its boundary (a
     * neighbour in an earlier window) */
    for (int v = 0; v < n; v++) {
        if (win[v] < 0)
            continue;
        bool boundary = false;
        for (int k = ptr[v]; k < ptr[v + 1] && !boundary; k++) {
            int w = adj[k];
            boundary = win[w] >= 0 && win[w] < win[v];
        }
        key[v] = 3 * win[v] + (boundary ? 2 : 0);
    }
    /* by component (hubs and boundaries all in one), keeping the chain order: a counting sort
     * into list, then by key, stably, back into keep */
    for (int c = 0; c <= ncomp; c++)
        count[c] = 0;
    for (int j = 0; j < sparse; j++) {
        int v = keep[j];
        int c = key[v] % 3 == 0 ? comp[v] + 1 : 0;
        count[c]++;
    }
    for (int c = 0, at = 0; c <= ncomp; c++) {
        int k = count[c];
        count[c] = at;
        at += k;
    }
    for (int j = 0; j < sparse; j++) {
        int v = keep[j];
        int c = key[v] % 3 == 0 ? comp[v] + 1 : 0;
        list[count[c]++] = v;
    }
    int nkeys = 3 * nwin;
    for (int k = 0; k <= nkeys; k++)
        count2[k] = 0;
    for (int j = 0; j < sparse; j++)
        count2[key[list[j]]]++;
    for (int k = 0, at = 0; k <= nkeys; k++) {
        int c = count2[k];
        count2[k] = at;
        at += c;
    }
    for (int j = 0; j < sparse; j++) {
        int v = list[j];
        keep[count2[key[v]]++] = v;
    }
    return true;
}

void myo_frontal_analyse(int n, int nz, const int *irn, const int *icn, int *keep, int *work,
                         struct myo_frontal_info *info)
{
    memset(info, 0, sizeof *info);
    int *ptr = work, *adj = ptr + n + 1, *deg = adj + 2 * (size_t)nz, *queue = deg + n;
    int *mark = queue + n, *first = mark + n, *dist = first + n, *prio = dist + n;
    int *status = prio + n, *order2 = status + n;
    for (int v = 0; v < n; v++)
        deg[v] = 0;
    for (int k = 0; k < nz; k++) {
        int i = irn[k] - 1, j = icn[k] - 1;
        if (i < 0 || i >= n || j < 0 || j >= n) {
            info->status = MYO_FRONTAL_BAD_INDEX;
            return;
        }
        if (i != j) {
            deg[i]++;
            deg[j]++;
        }
    }
    ptr[0] = 0;
    for (int v = 0; v < n; v++)
        ptr[v + 1] = ptr[v] + deg[v];
    for (int v = 0; v < n; v++)
        first[v] = ptr[v]; /* fill cursor */
    for (int k = 0; k < nz; k++) {
        int i = irn[k] - 1, j = icn[k] - 1;
        if (i != j) {
            adj[first[i]++] = j;
            adj[first[j]++] = i;
        }
    }

    /* reverse Cuthill-McKee, one connected component at a time, each from a pseudo-peripheral
     * vertex (George and Liu: repeat the search from a vertex of least degree in the last
     * level while the depth grows). mark: -1 ordered, else the stamp of the last search. */
    for (int v = 0; v < n; v++)
        mark[v] = 0;
    /* dense rows go last, outside the searches: one unknown coupled to every node (the free
     * final time of objective endurance) puts every node two steps from every other, and an
     * order of that graph has fronts as wide as the chain. Ordered last, each widens the front
     * by one. Dense, as AMD counts it (Amestoy, Davis and Duff, SIAM J. Matrix Anal. Appl. 17,
     * 1996; its default): more than 10 sqrt(n) neighbours, and at least 16 */
    double dense_deg = 10.0 * sqrt((double)n);
    int ndense = 0;
    for (int v = 0; v < n; v++)
        if (deg[v] >= 16 && deg[v] > dense_deg) {
            mark[v] = -1;  /* not searched */
            status[v] = 3; /* never a candidate of sloan() */
            dist[v] = 0;   /* never given a distance */
            ndense++;
        }
    int sparse = n - ndense, ordered = 0, stamp = 0;
    for (int start = 0; start < n; start++) {
        if (mark[start] < 0)
            continue;
        int root = start, depth = -1, last;
        for (int tries = 0; tries < 8; tries++) {
            int d, reached = bfs(root, ptr, adj, deg, mark, ++stamp, queue, false, &d, &last);
            if (d <= depth)
                break;
            depth = d;
            int best = queue[last]; /* the vertex of least degree in the last level */
            for (int i = last + 1; i < reached; i++)
                if (deg[queue[i]] < deg[best])
                    best = queue[i];
            root = best;
        }
        /* Sloan from the far end of the last search (the root is its pseudo-peripheral
         * partner): distances to the root by one more search */
        int d, reached = bfs(root, ptr, adj, deg, mark, ++stamp, queue, false, &d, &last);
        int far = queue[last];
        for (int i = last + 1; i < reached; i++)
            if (deg[queue[i]] < deg[far])
                far = queue[i];
        /* the distances to root, in the search's order */
        for (int i = 0; i < reached; i++) {
            dist[queue[i]] = -1;
            status[queue[i]] = 0;
        }
        dist[root] = 0;
        for (int i = 0; i < reached; i++) {
            int v = queue[i];
            for (int k = ptr[v]; k < ptr[v + 1]; k++)
                if (dist[adj[k]] < 0)
                    dist[adj[k]] = dist[v] + 1;
        }
        sloan(far, ptr, adj, deg, dist, prio, status, first, order2 + ordered);
        reached = bfs(root, ptr, adj, deg, mark, ++stamp, queue, true, &d, &last);
        for (int i = 0; i < reached; i++) {
            int w = queue[i];
            mark[w] = -1;
            keep[sparse - 1 - (ordered + i)] = w; /* reversed */
        }
        ordered += reached;
    }
    for (int v = 0, j = sparse; v < n; v++)
        if (deg[v] >= 16 && deg[v] > dense_deg) {
            keep[j] = v;
            order2[j++] = v;
        }

    /* keep the order with the smaller work: Sloan's on chains, but reverse Cuthill-McKee is
     * the safer one on graphs Sloan's priorities were not made for */
    int *pos = keep + n, *pos2 = mark, max_front, max2;
    size_t entries, entries2;
    for (int j = 0; j < n; j++) {
        pos[keep[j]] = j;
        pos2[order2[j]] = j;
    }
    double w1 = profile(n, ptr, adj, pos, first, queue, &max_front, &entries);
    double w2 = profile(n, ptr, adj, pos2, first, queue, &max2, &entries2);
    if (w2 < w1) {
        for (int j = 0; j < n; j++) {
            keep[j] = order2[j];
            pos[order2[j]] = j;
        }
        max_front = max2;
        entries = entries2;
    }
    int *count = order2 + n, *count2 = count + n + 1, hub_deg;
    bool hubs = hub_order(n, ptr, adj, deg, keep, &hub_deg, dist, prio, queue, status, order2,
                          count, count2);
    if (hubs) {
        for (int j = 0; j < n; j++)
            pos[keep[j]] = j;
        profile(n, ptr, adj, pos, first, queue, &max_front, &entries);
    }
    if (n >= 2)
        keep[2 * (size_t)n + 1] = hubs ? hub_deg : 0; /* the factorization finds them again */
    if (n >= 3)
        keep[2 * (size_t)n + 2] = 0; /* no order adopted yet (myo_frontal_factor()) */
    int cap = front_capacity(max_front);
    keep[2 * (size_t)n] = cap;
    info->max_front = max_front;
    info->factor_size = entries;
    if (max_front > MYO_FRONTAL_MAX_FRONT) {
        info->status = MYO_FRONTAL_FRONT_TOO_BIG;
        return;
    }
    /* a quarter more for delayed pivots */
    needs(n, nz, cap, entries + entries / 4, (size_t)n, info);
    info->status = MYO_FRONTAL_OK;
}

/* ---------------------------------------------------------------------------------------- */

struct front {
    double *f; /* cap x cap, column-major; only the lower triangle (row >= column) is kept */
    int cap, size;
    int *var;  /* the variable in every slot */
    int *cand; /* the fully summed slots, ns of them */
    int ns;
    int *rows;     /* scratch: the rows of a pivot's nonzero columns */
    double *g, *h; /* scratch: a pivot's columns, gathered */
    int *slot;     /* the slot of every variable, -1 when not in the front */
    int *pivoted;  /* the variables in the order they were eliminated, npivoted of them */
    int npivoted;
    /* the factor being written */
    int *iw;
    double *a;
    size_t iw_end, iw_cap, a_end, a_cap;
    bool overflow;
    int pivots;
    size_t entries;
    double ops;
    int negative, two_by_two;
};

/* the place of entry (i, k), either triangle */
static inline double *at(struct front *fr, int i, int k)
{
    int r = i > k ? i : k, c = i > k ? k : i;
    return &fr->f[(size_t)c * (size_t)fr->cap + (size_t)r];
}

static inline double diag(const struct front *fr, int p)
{
    return fr->f[(size_t)p * (size_t)fr->cap + (size_t)p];
}

/* column p of the symmetric front into g: the stored column below the diagonal, row p (with
 * stride cap) above it */
static void gather(const struct front *fr, int p, double *g)
{
    size_t cap = (size_t)fr->cap;
    for (int i = 0; i < p; i++)
        g[i] = fr->f[(size_t)i * cap + (size_t)p];
    const double *col = &fr->f[(size_t)p * cap];
    for (int i = p; i < fr->size; i++)
        g[i] = col[i];
}

static int add_slot(struct front *fr, int v)
{
    int s = fr->size++;
    for (int i = 0; i <= s; i++) /* row s */
        fr->f[(size_t)i * (size_t)fr->cap + (size_t)s] = 0.0;
    fr->var[s] = v;
    fr->slot[v] = s;
    return s;
}

/* removes slot p; the last slot takes its place */
static void drop_slot(struct front *fr, int p)
{
    int last = --fr->size;
    fr->slot[fr->var[p]] = -1;
    for (int c = 0; c < fr->ns; c++)
        if (fr->cand[c] == p) {
            fr->cand[c] = fr->cand[--fr->ns];
            break;
        }
    if (p == last)
        return;
    for (int c = 0; c < fr->ns; c++)
        if (fr->cand[c] == last)
            fr->cand[c] = p;
    size_t cap = (size_t)fr->cap;
    double *f = fr->f;
    /* new (p, i) = old (last, i), which is stored in row last (i < last); below the diagonal
     * that is row p of column i for i < p, and column p for i > p */
    for (int i = 0; i < p; i++)
        f[(size_t)i * cap + (size_t)p] = f[(size_t)i * cap + (size_t)last];
    for (int i = p + 1; i < last; i++)
        f[(size_t)p * cap + (size_t)i] = f[(size_t)i * cap + (size_t)last];
    f[(size_t)p * cap + (size_t)p] = f[(size_t)last * cap + (size_t)last];
    fr->var[p] = fr->var[last];
    fr->slot[fr->var[p]] = p;
}

/* max |g[i]| over the rows but p and skip (the branch-free form vectorizes) */
static double column_max(const struct front *fr, double *g, int p, int skip)
{
    double keep_p = g[p], keep_skip = skip >= 0 ? g[skip] : 0.0;
    g[p] = 0.0;
    if (skip >= 0)
        g[skip] = 0.0;
    /* four running maxima: one would wait for the last at every row (the max is exact, so
     * the order does not change it) */
    double m0 = 0.0, m1 = 0.0, m2 = 0.0, m3 = 0.0;
    int size = fr->size, i = 0;
    for (; i + 4 <= size; i += 4) {
        double v0 = fabs(g[i]), v1 = fabs(g[i + 1]), v2 = fabs(g[i + 2]), v3 = fabs(g[i + 3]);
        m0 = v0 > m0 ? v0 : m0;
        m1 = v1 > m1 ? v1 : m1;
        m2 = v2 > m2 ? v2 : m2;
        m3 = v3 > m3 ? v3 : m3;
    }
    for (; i < size; i++) {
        double v = fabs(g[i]);
        m0 = v > m0 ? v : m0;
    }
    m0 = m1 > m0 ? m1 : m0;
    m2 = m3 > m2 ? m3 : m2;
    double m = m2 > m0 ? m2 : m0;
    g[p] = keep_p;
    if (skip >= 0)
        g[skip] = keep_skip;
    return m;
}

/* Reserves the record of a pivot on slot p (and q, for a 2x2) with rows rows and writes its
 * head; *ints points to the rows' variables, *vals to the pivot's inverse, then L's columns.
 * NULL pointers on overflow (the sizes are still counted). Every pivot passes here, so the
 * pivot order (fr->pivoted) is appended here too. */
static void reserve(struct front *fr, int type, int rows, int p, int q, int **ints, double **vals)
{
    size_t head = (size_t)(type == 1 ? 3 : 4);
    size_t ni = head + (size_t)rows + 2;
    size_t na = (size_t)(type == 1 ? 1 : 3) + (size_t)type * (size_t)rows;
    *ints = NULL;
    *vals = NULL;
    if (!fr->overflow && fr->iw_end + ni <= fr->iw_cap && fr->a_end + na <= fr->a_cap) {
        int *rec = fr->iw + fr->iw_end;
        rec[0] = type;
        rec[1] = rows;
        rec[2] = fr->var[p];
        if (type == 2)
            rec[3] = fr->var[q];
        rec[ni - 2] = (int)fr->iw_end;
        rec[ni - 1] = (int)fr->a_end;
        *ints = rec + head;
        *vals = fr->a + fr->a_end;
    } else {
        fr->overflow = true;
    }
    fr->iw_end += ni;
    fr->a_end += na;
    fr->pivots++;
    fr->pivoted[fr->npivoted++] = fr->var[p];
    if (type == 2)
        fr->pivoted[fr->npivoted++] = fr->var[q];
    fr->entries += (size_t)type * (size_t)rows;
    fr->ops += (double)type * 0.5 * (double)rows * (double)(rows + 1);
}

/* The rows where g (or g or h) is nonzero, but p and q, in increasing order (about half the
 * front in a KKT chain): the factor keeps only these rows of the pivot's columns, and the Schur
 * update only these columns of the front. */
static int nonzero_rows(const struct front *fr, const double *g, const double *h, int p, int q)
{
    int count = 0;
    for (int i = 0; i < fr->size; i++)
        if (i != p && i != q && (g[i] != 0.0 || (h != NULL && h[i] != 0.0)))
            fr->rows[count++] = i;
    return count;
}

/* Whether a pivot's Schur update goes down its nonzero rows only, through their list, rather
 * than densely down the rest of every nonzero column (which vectorizes, and pays while the
 * column is more than a few percent nonzero, as on a chain order's fronts). The hub order's
 * fronts hold the states of every muscle, but a muscle's pivots have nonzeros in its own
 * rows and the window's hubs only. Both give the same factor: the rows left out have a zero
 * multiplier. */
static inline bool sparse_update(int nr, int size)
{
    return SPARSE_RATIO * nr < size;
}

/* eliminates slot p, whose column is gathered in fr->g */
static void eliminate_1x1(struct front *fr, int p)
{
    size_t cap = (size_t)fr->cap;
    double *g = fr->g;
    double d = g[p], dinv = 1.0 / d;
    if (d < 0)
        fr->negative++;
    const int *z = fr->rows;
    int nr = nonzero_rows(fr, g, NULL, p, -1);
    int *ints;
    double *vals;
    reserve(fr, 1, nr, p, -1, &ints, &vals);
    if (ints != NULL) {
        vals[0] = dinv;
        for (int r = 0; r < nr; r++) {
            ints[r] = fr->var[z[r]];
            vals[1 + r] = g[z[r]] * dinv;
        }
    }
    /* F[i][k] -= g_i g_k / d for i >= k, over the columns k in z; down each column densely
     * (g is 0 outside z, so those rows do not change, and row p is dropped): contiguous, so
     * it vectorizes, which pays more than skipping the zero rows */
    int size = fr->size;
    if (sparse_update(nr, size)) {
        for (int c = 0; c < nr; c++) {
            int k = z[c];
            double *fk = &fr->f[(size_t)k * cap];
            double s = g[k] * dinv;
            for (int r = c; r < nr; r++)
                fk[z[r]] -= s * g[z[r]];
        }
    } else {
        for (int c = 0; c < nr; c++) {
            int k = z[c];
            double *fk = &fr->f[(size_t)k * cap];
            double s = g[k] * dinv;
            for (int i = k; i < size; i++)
                fk[i] -= s * g[i];
        }
    }
    drop_slot(fr, p);
}

static void eliminate_2x2(struct front *fr, int p, int q)
{
    size_t cap = (size_t)fr->cap;
    double *gp = fr->g, *gq = fr->h;
    gather(fr, p, gp);
    gather(fr, q, gq);
    double a = gp[p], b = gp[q], c = gq[q];
    double det = a * c - b * b;
    double e11 = c / det, e12 = -b / det, e22 = a / det;
    if (det < 0)
        fr->negative++;
    else if (a < 0)
        fr->negative += 2;
    fr->two_by_two++;
    const int *z = fr->rows;
    int nr = nonzero_rows(fr, gp, gq, p, q);
    int *ints;
    double *vals;
    reserve(fr, 2, nr, p, q, &ints, &vals);
    if (ints != NULL) {
        vals[0] = e11;
        vals[1] = e12;
        vals[2] = e22;
        for (int r = 0; r < nr; r++) {
            int i = z[r];
            ints[r] = fr->var[i];
            vals[3 + r] = gp[i] * e11 + gq[i] * e12;
            vals[3 + nr + r] = gp[i] * e12 + gq[i] * e22;
        }
    }
    /* F[i][k] -= l_ip F[p][k] + l_iq F[q][k], l_i = (F_ip, F_iq) P^-1, for i >= k */
    int size = fr->size;
    bool sparse = sparse_update(nr, size);
    for (int cc = 0; cc < nr; cc++) {
        int k = z[cc];
        double xp = gp[k], xq = gq[k];
        double sp = xp * e11 + xq * e12, sq = xp * e12 + xq * e22;
        double *fk = &fr->f[(size_t)k * cap];
        if (sparse)
            for (int r = cc; r < nr; r++)
                fk[z[r]] -= sp * gp[z[r]] + sq * gq[z[r]];
        else
            for (int i = k; i < size; i++) /* densely, as in eliminate_1x1 */
                fk[i] -= sp * gp[i] + sq * gq[i];
    }
    /* drop the higher slot first so that the lower one keeps its place */
    if (p > q) {
        drop_slot(fr, p);
        drop_slot(fr, q);
    } else {
        drop_slot(fr, q);
        drop_slot(fr, p);
    }
}

/* Eliminates fully summed variables while one passes the threshold test. With last set every
 * variable is fully summed and one must go: the largest pivot is then taken. Returns false on
 * a zero pivot. */
static bool eliminate(struct front *fr, double u, bool last)
{
    double *g = fr->g, *h = fr->h;
    for (;;) {
        int found = -1, partner = -1, last_gathered = -1; /* the column in g */
        for (int c = 0; c < fr->ns && found < 0; c++) {
            int p = fr->cand[c];
            double d = fabs(diag(fr, p));
            if (d == 0.0)
                continue;
            gather(fr, p, g);
            last_gathered = p;
            if (d >= u * column_max(fr, g, p, -1))
                found = p;
        }
        for (int ci = 0; ci < fr->ns && found < 0; ci++) {
            int p = fr->cand[ci];
            /* 2x2 with the fully summed partner of largest coupling */
            int q = -1;
            double big = 0.0;
            for (int cj = 0; cj < fr->ns; cj++) {
                int i = fr->cand[cj];
                if (i != p && fabs(*at(fr, i, p)) > big) {
                    big = fabs(*at(fr, i, p));
                    q = i;
                }
            }
            if (q < 0)
                continue;
            double a = diag(fr, p), b = *at(fr, q, p), c = diag(fr, q);
            double det = a * c - b * b;
            if (det == 0.0)
                continue;
            gather(fr, p, g);
            gather(fr, q, h);
            last_gathered = -1;
            double mp = column_max(fr, g, p, q), mq = column_max(fr, h, q, p);
            /* |P^-1| (mp, mq) <= 1/u, as MA27 */
            double ad = fabs(det);
            if (u * (fabs(c) * mp + fabs(b) * mq) <= ad &&
                u * (fabs(b) * mp + fabs(a) * mq) <= ad) {
                found = p;
                partner = q;
            }
        }
        if (found < 0 && last && fr->size > 0) {
            /* nothing passes the test: the largest 1x1, or the largest 2x2 determinant */
            double best = 0.0, best_det = 0.0;
            int bq = -1, bp = -1;
            for (int p = 0; p < fr->size; p++)
                if (fabs(diag(fr, p)) > best) {
                    best = fabs(diag(fr, p));
                    found = p;
                }
            for (int p = 0; p < fr->size; p++)
                for (int q = p + 1; q < fr->size; q++) {
                    double b = *at(fr, q, p);
                    double det = diag(fr, p) * diag(fr, q) - b * b;
                    if (fabs(det) > best_det) {
                        best_det = fabs(det);
                        bp = p;
                        bq = q;
                    }
                }
            if (found < 0 || (bp >= 0 && best_det > best * best)) {
                found = bp;
                partner = bq;
            }
            if (found < 0)
                return false; /* the remaining block is zero */
        }
        if (found < 0)
            return true;
        if (partner >= 0) {
            eliminate_2x2(fr, found, partner);
        } else {
            if (last_gathered != found)
                gather(fr, found, g);
            eliminate_1x1(fr, found);
        }
    }
}

/* The hub order's parts: comp[v] the component of v in the graph without the hubs and dense
 * rows (as hub_order() finds them: hub_deg neighbours or more), -1 for those; by union-find
 * over the entries, deg as scratch. Leaves cslot at -1. */
static void components(int n, int nz, const int *irn, const int *icn, int hub_deg, int *deg,
                       int *comp, int *cslot)
{
    for (int v = 0; v < n; v++)
        deg[v] = 0;
    for (int k = 0; k < nz; k++) {
        int i = irn[k] - 1, j = icn[k] - 1;
        if (i != j) {
            deg[i]++;
            deg[j]++;
        }
    }
    double dense_deg = 10.0 * sqrt((double)n);
    for (int v = 0; v < n; v++) {
        bool dense = deg[v] >= 16 && deg[v] > dense_deg;
        comp[v] = dense || deg[v] >= hub_deg ? -1 : v;
        cslot[v] = -1;
    }
    /* comp is the union-find forest: a root is its own parent, the smaller index of two */
    for (int k = 0; k < nz; k++) {
        int i = irn[k] - 1, j = icn[k] - 1;
        if (i == j || comp[i] < 0 || comp[j] < 0)
            continue;
        while (comp[i] != i) {
            comp[i] = comp[comp[i]]; /* path halving */
            i = comp[i];
        }
        while (comp[j] != j) {
            comp[j] = comp[comp[j]];
            j = comp[j];
        }
        if (i != j)
            comp[i > j ? i : j] = i > j ? j : i;
    }
    for (int v = 0; v < n; v++)
        if (comp[v] >= 0) {
            int r = v;
            while (comp[r] != r)
                r = comp[r];
            comp[v] = r;
        }
}

/* the factor being written passes from one front to the other */
static void hand_over(struct front *to, const struct front *from)
{
    to->iw_end = from->iw_end;
    to->a_end = from->a_end;
    to->overflow = from->overflow;
    to->pivots = from->pivots;
    to->entries = from->entries;
    to->ops = from->ops;
    to->negative = from->negative;
    to->two_by_two = from->two_by_two;
    to->npivoted = from->npivoted;
}

/* Adds what is left of the child front ch into the main front fr (the multifrontal method's
 * extend-add): the child's variables are in no other front, the others (hubs, a window's
 * boundary) have their main slots; a fully summed variable that had to wait stays a
 * candidate. Empties ch. Returns false when fr has no room (nothing is changed then but
 * the factor's bookkeeping, and the factorization starts again with a bigger front). */
static bool close_child(struct front *fr, struct front *ch)
{
    hand_over(fr, ch);
    int grown = 0, size = ch->size;
    for (int s = 0; s < size; s++)
        grown += fr->slot[ch->var[s]] < 0;
    if (fr->size + grown > fr->cap)
        return false;
    int *map = fr->rows; /* scratch */
    for (int s = 0; s < size; s++) {
        int v = ch->var[s];
        map[s] = fr->slot[v] < 0 ? add_slot(fr, v) : fr->slot[v];
    }
    size_t cap = (size_t)ch->cap;
    for (int b = 0; b < size; b++) {
        const double *col = &ch->f[(size_t)b * cap];
        for (int r = b; r < size; r++)
            if (col[r] != 0.0)
                *at(fr, map[r], map[b]) += col[r];
    }
    for (int c = 0; c < ch->ns; c++)
        fr->cand[fr->ns++] = map[ch->cand[c]];
    for (int s = 0; s < size; s++)
        ch->slot[ch->var[s]] = -1;
    ch->size = 0;
    ch->ns = 0;
    return true;
}

void myo_frontal_factor(int n, int nz, const int *irn, const int *icn, double *a, size_t la,
                        int *iw, size_t liw, int *keep, double pivot_tolerance,
                        struct myo_frontal_info *info)
{
    memset(info, 0, sizeof *info);
    const int *order = keep, *pos = keep + n;
    int cap = keep[2 * (size_t)n];
    double u = pivot_tolerance > 0.5 ? 0.5 : pivot_tolerance;
    if (!(u >= 0.0))
        u = 0.0;
    /* the hub order eliminates a muscle's part of a window before the hubs that tie it to
     * the others: with MA27's 1e-8 it took pivots whose growth left residuals of 1e-3 and a
     * wrong inertia (on bench_frontal's 10-30 muscle matrices; 1e-4: 1e-9 and exact) */
    if (n >= 2 && keep[2 * (size_t)n + 1] > 0 && u < HUB_PIVOT_TOLERANCE)
        u = HUB_PIVOT_TOLERANCE;

    size_t fixed_a = fixed_doubles(nz, cap), fixed_i = fixed_ints(n, nz, cap);
    if (la < fixed_a + (size_t)nz || liw < fixed_i + HEADER) {
        needs(n, nz, cap, (size_t)nz, (size_t)n, info);
        info->status = la < fixed_a + (size_t)nz ? MYO_FRONTAL_NEED_DOUBLES : MYO_FRONTAL_NEED_INTS;
        return;
    }
    double *sorted = a + la - nz, *fbuf = sorted - (size_t)cap * (size_t)cap;
    double *gbuf = fbuf - 2 * (size_t)cap;           /* two gathered columns */
    double *cbuf = gbuf - (size_t)cap * (size_t)cap; /* the child front */
    int *start = iw + liw - fixed_i;                 /* n + 1 */
    int *rows = start + n + 1;                       /* nz */
    int *slot = rows + nz;                           /* n */
    int *var = slot + n;                             /* cap */
    int *cand = var + cap;                           /* cap */
    int *nzrows = cand + cap;                        /* cap */
    int *pivoted = nzrows + cap;                     /* n */
    int *cslot = pivoted + n;                        /* n */
    int *cvar = cslot + n;                           /* cap */
    int *ccand = cvar + cap;                         /* cap */
    int *comp = ccand + cap;                         /* n */
    int *cdeg = comp + n;                            /* n */

    /* sort the entries by the step that assembles them, min(pos i, pos j) */
    for (int j = 0; j <= n; j++)
        start[j] = 0;
    for (int k = 0; k < nz; k++) {
        int i = irn[k] - 1, j = icn[k] - 1;
        int s = pos[i] < pos[j] ? pos[i] : pos[j];
        start[s + 1]++;
        if (!isfinite(a[k])) {
            info->status = MYO_FRONTAL_NOT_FINITE;
            return;
        }
    }
    for (int j = 0; j < n; j++)
        start[j + 1] += start[j];
    for (int k = 0; k < nz; k++) {
        int i = irn[k] - 1, j = icn[k] - 1;
        int s = pos[i] < pos[j] ? pos[i] : pos[j];
        int other = pos[i] < pos[j] ? j : i;
        int at = start[s]++;
        sorted[at] = a[k];
        rows[at] = other;
    }
    for (int j = n; j > 0; j--) /* back to the starts */
        start[j] = start[j - 1];
    start[0] = 0;

    for (int v = 0; v < n; v++)
        slot[v] = -1;
    struct front fr = {.f = fbuf,
                       .cap = cap,
                       .var = var,
                       .cand = cand,
                       .rows = nzrows,
                       .g = gbuf,
                       .h = gbuf + cap,
                       .slot = slot,
                       .pivoted = pivoted,
                       .iw = iw,
                       .a = a,
                       .iw_end = HEADER,
                       .iw_cap = liw - fixed_i,
                       .a_end = 0,
                       .a_cap = (size_t)(cbuf - a)};
    struct front ch = fr;
    ch.f = cbuf;
    ch.var = cvar;
    ch.cand = ccand;
    ch.slot = cslot;
    int hub_deg = n >= 2 ? keep[2 * (size_t)n + 1] : 0, child_comp = -1;
    bool hubs = hub_deg > 0, in_child = false;
    if (hubs)
        components(n, nz, irn, icn, hub_deg, cdeg, comp, cslot);
    int max_front = 0;
    bool singular = false, no_room = false;
    for (int j = 0; j < n && !singular; j++) {
        int v = order[j];
        /* the hub order (hub_order()): a variable that no assembly has brought into the
         * main front yet starts a child front (a muscle's part of a window), which takes the
         * variables after it while they are in it and not in the main front; then its rest
         * is added into the main front */
        if (in_child && (slot[v] >= 0 || comp[v] != child_comp)) {
            in_child = false;
            if (!close_child(&fr, &ch)) {
                no_room = true;
                break;
            }
        }
        if (hubs && !in_child && slot[v] < 0 && comp[v] >= 0 && j < n - 1) {
            in_child = true;
            child_comp = comp[v];
            hand_over(&ch, &fr);
        }
        struct front *cur = in_child ? &ch : &fr;
        int sv = cur->slot[v];
        /* room for v and its new neighbours */
        int need = cur->size + 1 + (start[j + 1] - start[j]);
        if (need > cap) {
            int grown = 0;
            for (int k = start[j]; k < start[j + 1]; k++)
                grown += cur->slot[rows[k]] < 0 && rows[k] != v;
            need = cur->size + (sv < 0) + grown;
        }
        if (need > cap) {
            no_room = true;
            break;
        }
        if (sv < 0)
            sv = add_slot(cur, v);
        for (int k = start[j]; k < start[j + 1]; k++) {
            int w = rows[k];
            int sw = cur->slot[w] < 0 ? add_slot(cur, w) : cur->slot[w];
            *at(cur, sw, sv) += sorted[k];
        }
        cur->cand[cur->ns++] = sv;
        if (cur->size > max_front)
            max_front = cur->size;
        singular = !eliminate(cur, u, !in_child && j == n - 1);
        if (cur->ns > 0)
            info->delayed++; /* a step after which a fully summed variable waits */
    }
    if (!no_room && in_child)
        no_room = !close_child(&fr, &ch);
    if (!no_room && !singular && fr.size > 0)
        singular = !eliminate(&fr, u, true);
    if (no_room) { /* delayed pivots overflowed a front */
        if (in_child)
            hand_over(&fr, &ch);
        int bigger = cap * 2 > MYO_FRONTAL_MAX_FRONT ? MYO_FRONTAL_MAX_FRONT : cap * 2;
        if (bigger <= cap) {
            info->status = MYO_FRONTAL_FRONT_TOO_BIG;
            return;
        }
        keep[2 * (size_t)n] = bigger;
        needs(n, nz, bigger, fr.entries * 2 + (size_t)nz, (size_t)n, info);
        info->status = MYO_FRONTAL_NEED_DOUBLES;
        return;
    }
    info->max_front = max_front;
    info->negative_eigenvalues = fr.negative;
    info->two_by_two = fr.two_by_two;
    info->factor_size = fr.entries;
    info->ops = fr.ops;
    if (fr.overflow) {
        needs(n, nz, cap, 0, 0, info);
        info->need_doubles += fr.a_end;
        info->need_ints += fr.iw_end;
        info->status = fr.a_end > fr.a_cap ? MYO_FRONTAL_NEED_DOUBLES : MYO_FRONTAL_NEED_INTS;
        return;
    }
    iw[0] = FACTOR_MAGIC;
    iw[1] = fr.pivots;
    iw[2] = (int)fr.iw_end;
    iw[3] = (int)fr.a_end;
    info->status = singular ? MYO_FRONTAL_SINGULAR : MYO_FRONTAL_OK;
    /* the next factorization follows the order the pivots were taken in: no variable waits
     * whose wait was structural, and the front is no wider (at every step it holds a subset
     * of this one's); measured in docs/performance.md */
    if (!singular && fr.npivoted == n && hubs) {
        /* in the hub order not when its front grew: each factorization's waits moved some
         * variables later, and over a solve the order drifted away from the windows (30
         * muscles, fatigue 20 s, 675 iterations: the front 244 -> 381, the work 3.9 -> 5.9e7);
         * keep[2n+2] holds the narrowest front of an adopted order */
        int *best = &keep[2 * (size_t)n + 2];
        if (*best > 0 && max_front > *best + HUB_FRONT_SLACK)
            return;
        if (*best == 0 || max_front < *best)
            *best = max_front;
    }
    if (!singular && fr.npivoted == n)
        for (int j = 0; j < n; j++) {
            keep[j] = pivoted[j];
            keep[n + pivoted[j]] = j;
        }
}

void myo_frontal_solve(int n, const double *a, const int *iw, double *rhs)
{
    (void)n;
    if (iw[0] != FACTOR_MAGIC)
        return;
    int pivots = iw[1];
    size_t ip = HEADER, ap = 0;
    for (int s = 0; s < pivots; s++) {
        const int *rec = iw + ip;
        int type = rec[0], rows = rec[1];
        const double *v = a + ap;
        if (type == 1) {
            int p = rec[2];
            const int *r = rec + 3;
            double x = rhs[p];
            const double *l = v + 1;
            for (int i = 0; i < rows; i++)
                rhs[r[i]] -= l[i] * x;
            rhs[p] = x * v[0];
            ip += 3 + (size_t)rows + 2;
            ap += 1 + (size_t)rows;
        } else {
            int p = rec[2], q = rec[3];
            const int *r = rec + 4;
            double xp = rhs[p], xq = rhs[q];
            const double *lp = v + 3, *lq = lp + rows;
            for (int i = 0; i < rows; i++)
                rhs[r[i]] -= lp[i] * xp + lq[i] * xq;
            rhs[p] = v[0] * xp + v[1] * xq;
            rhs[q] = v[1] * xp + v[2] * xq;
            ip += 4 + (size_t)rows + 2;
            ap += 3 + 2 * (size_t)rows;
        }
    }
    size_t end = (size_t)iw[2];
    while (end > HEADER) {
        size_t rs = (size_t)iw[end - 2];
        const int *rec = iw + rs;
        const double *v = a + iw[end - 1];
        int type = rec[0], rows = rec[1];
        if (type == 1) {
            const int *r = rec + 3;
            const double *l = v + 1;
            double s = 0.0;
            for (int i = 0; i < rows; i++)
                s += l[i] * rhs[r[i]];
            rhs[rec[2]] -= s;
        } else {
            const int *r = rec + 4;
            const double *lp = v + 3, *lq = lp + rows;
            double sp = 0.0, sq = 0.0;
            for (int i = 0; i < rows; i++) {
                sp += lp[i] * rhs[r[i]];
                sq += lq[i] * rhs[r[i]];
            }
            rhs[rec[2]] -= sp;
            rhs[rec[3]] -= sq;
        }
        end = rs;
    }
}
