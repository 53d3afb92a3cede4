/* steady_solve (solve.h): the periodic steady state as a fixed point x = G(x), on a linear map
 * whose fixed point is known.  What it must hold: the answer meets the tolerance on the map
 * itself (not on a damped one), it is the last point evaluated (so that the carry a map keeps
 * between evaluations is the answer's), no point is evaluated twice in a row (a cycle that
 * could only repeat the last one's result), and the answer is as close to the fixed point as
 * the residual allows. */
#include "tdtest.h"

#include "tdsim/solve.h"

#include <string.h>

#define N 4
#define MAX_CALLS 400

/* G(x) = x* + A (x - x*), A lower triangular: its eigenvalues are its diagonal. */
typedef struct lin_map {
    double A[N][N], xs[N], scale[N];
    int calls, accepted_after; /* evaluations made; the evaluation count at the last accept */
    double x[MAX_CALLS][N];    /* every point evaluated ... */
    double r[MAX_CALLS];       /* ... and its residual max |G(x) - x| / scale */
} lin_map;

static td_status lin_G(const double *x, double *gx, void *user, td_error *err)
{
    lin_map *m = user;
    (void)err;
    double r = 0;
    for (int i = 0; i < N; i++) {
        gx[i] = m->xs[i];
        for (int j = 0; j < N; j++)
            gx[i] += m->A[i][j] * (x[j] - m->xs[j]);
        const double d = fabs(gx[i] - x[i]) / m->scale[i];
        r = d > r ? d : r;
    }
    if (m->calls < MAX_CALLS) {
        memcpy(m->x[m->calls], x, sizeof m->x[0]);
        m->r[m->calls] = r;
    }
    m->calls++;
    return TD_OK;
}

static void lin_accept(void *user)
{
    lin_map *m = user;
    m->accepted_after = m->calls;
}

static void lin_init(lin_map *m)
{
    static const double A[N][N] = {{0.93, 0, 0, 0},
                                   {0.0385, 0.71, 0, 0},
                                   {-0.917, 1.21, -0.45, 0},
                                   {0.00213, -0.00051, 0.00037, 0.385}};
    static const double xs[N] = {2.385, -0.617, 13.9, 0.0451};
    static const double scale[N] = {1, 0.5, 10, 0.01};
    memset(m, 0, sizeof *m);
    memcpy(m->A, A, sizeof A);
    memcpy(m->xs, xs, sizeof xs);
    memcpy(m->scale, scale, sizeof scale);
}

/* || D^-1 (I - A)^-1 D ||_inf by solving the triangular system column by column: the bound on
 * the scaled distance to the fixed point per unit of scaled residual. */
static double inverse_norm(const lin_map *m)
{
    double worst = 0, col[N][N];
    for (int c = 0; c < N; c++) { /* (I - A) z = D e_c, z -> D^-1 z */
        double z[N];
        for (int i = 0; i < N; i++) {
            double rhs = i == c ? m->scale[c] : 0;
            for (int j = 0; j < i; j++)
                rhs += m->A[i][j] * z[j];
            z[i] = rhs / (1 - m->A[i][i]);
        }
        for (int i = 0; i < N; i++)
            col[i][c] = z[i] / m->scale[i];
    }
    for (int i = 0; i < N; i++) {
        double row = 0;
        for (int c = 0; c < N; c++)
            row += fabs(col[i][c]);
        worst = row > worst ? row : worst;
    }
    return worst;
}

static void check_search(int method, double damping, int warmup)
{
    lin_map m;
    lin_init(&m);
    const steady_params p = {.method = method,
                             .tol = 2.385e-7,
                             .max_cycles = 300,
                             .anderson_m = 5,
                             .damping = damping,
                             .warmup = warmup};
    double x[N] = {0.5, 0.25, -3.1, 0.2};
    steady_result res;
    td_error err;
    assert_ok(steady_solve(N, lin_G, lin_accept, &m, x, m.scale, &p, &res, &err), &err);
    assert_true(res.converged);
    assert_int_equal(res.evals, m.calls);
    assert_true(m.calls < MAX_CALLS);
    const int last = m.calls - 1;
    /* the answer meets the tolerance on the map itself, and the solver reports that residual */
    if (method == STEADY_ACCEL) {
        /* the answer is the last point evaluated, accepted after that evaluation */
        assert_memory_equal(x, m.x[last], sizeof x);
        assert_int_equal(m.accepted_after, m.calls);
        assert_true(m.r[last] < p.tol);
        assert_abs(res.residual, m.r[last], 0);
        /* no evaluation repeats the one before it */
        for (int k = 1; k < m.calls; k++)
            if (memcmp(m.x[k], m.x[k - 1], sizeof m.x[k]) == 0)
                fail_msg("evaluations %d and %d of %d are at the same point", k, k + 1, m.calls);
    }
    double xg[N];
    lin_G(x, xg, &m, &err);
    double r = 0, d = 0;
    for (int i = 0; i < N; i++) {
        r = fmax(r, fabs(xg[i] - x[i]) / m.scale[i]);
        d = fmax(d, fabs(x[i] - m.xs[i]) / m.scale[i]);
    }
    if (method == STEADY_PLAIN) /* plain relaxation returns G of the last point evaluated */
        assert_true(m.r[last] < p.tol && r <= m.r[last]);
    else
        assert_abs(r, res.residual, 0);
    /* as close to the fixed point as its residual allows: x - x* = (I - A)^-1 (x - G(x)) */
    /* (tight along the slowest mode, where plain relaxation ends: a margin for rounding) */
    const double bound = inverse_norm(&m) * r * (1 + 1e-9);
    if (!(d <= bound))
        fail_msg("scaled distance to the fixed point %.6g above its bound %.6g", d, bound);
    assert_true(d > 0); /* not the fixed point itself: the bound above is not empty */
}

static void test_accelerated(void **state)
{
    (void)state;
    check_search(STEADY_ACCEL, 1, 3);
}

/* damped, the round runs on (1 - beta) x + beta G(x), whose residual is beta times the map's:
 * the stop must still read the map's own */
static void test_accelerated_damped(void **state)
{
    (void)state;
    check_search(STEADY_ACCEL, 0.615, 0);
}

static void test_plain(void **state)
{
    (void)state;
    check_search(STEADY_PLAIN, 1, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_accelerated),
        cmocka_unit_test(test_accelerated_damped),
        cmocka_unit_test(test_plain),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
