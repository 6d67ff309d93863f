/* Checks of the RODAS4 integrator on problems with exact solutions; prints "key value" lines
 * that tests/test_rodas4.py evaluates.
 *   order: global error at t = 1 of fixed steps h = 1/N (order 4: falls 16x per halving)
 *   stiff: Prothero-Robinson problems, eigenvalues -1e5 .. -1e9, over 1000 calls of 1e-3
 *   kink:  a kink of f at t = 1 and a crossing of y at t = 1 - sqrt(1/2), one call */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "rosenbrock.h"

#define MAX_N 5

static double work[RODAS4_WORK_SIZE(MAX_N, MAX_N)];
static size_t pivot[MAX_N];
static const double unit_nominal[MAX_N] = {1, 1, 1, 1, 1};

/* y' = -y */
static int decay(void *ctx, double t, const double *y, double *f) {
    (void)ctx;
    (void)t;
    f[0] = -y[0];
    return 0;
}

static int decay_jacobian(void *ctx, double t, const double *y, double *dfdy, double *ft) {
    (void)ctx;
    (void)t;
    (void)y;
    dfdy[0] = -1.0;
    ft[0] = 0.0;
    return 0;
}

/* Nonlinear and non-autonomous: y1' = cos(t) y1 -> exp(sin t), y2' = -y2^2 -> 1/(1 + t). */
static int nonlinear(void *ctx, double t, const double *y, double *f) {
    (void)ctx;
    f[0] = cos(t) * y[0];
    f[1] = -y[1] * y[1];
    return 0;
}

static int nonlinear_jacobian(void *ctx, double t, const double *y, double *dfdy, double *ft) {
    (void)ctx;
    dfdy[0] = cos(t);
    dfdy[1] = 0.0;
    dfdy[2] = 0.0;
    dfdy[3] = -2.0 * y[1];
    ft[0] = -sin(t) * y[0];
    ft[1] = 0.0;
    return 0;
}

/* y_k' = lambda_k (y_k - cos t) - sin t: smooth solution cos t after a transient layer. */
static const double LAMBDA[MAX_N] = {-1e5, -1e6, -1e7, -1e8, -1e9};

static int prothero(void *ctx, double t, const double *y, double *f) {
    size_t k;
    (void)ctx;
    for (k = 0; k < MAX_N; k++) f[k] = LAMBDA[k] * (y[k] - cos(t)) - sin(t);
    return 0;
}

static int prothero_jacobian(void *ctx, double t, const double *y, double *dfdy, double *ft) {
    size_t i, k;
    (void)ctx;
    (void)y;
    for (i = 0; i < MAX_N; i++) {
        for (k = 0; k < MAX_N; k++) dfdy[i * MAX_N + k] = i == k ? LAMBDA[k] : 0.0;
        ft[i] = LAMBDA[i] * sin(t) - cos(t);
    }
    return 0;
}

/* y' = max(0, 1 - t): y = t - t^2/2 up to the kink at t = 1, then 1/2. */
static int ramp(void *ctx, double t, const double *y, double *f) {
    (void)ctx;
    (void)y;
    f[0] = fmax(0.0, 1.0 - t);
    return 0;
}

static int ramp_jacobian(void *ctx, double t, const double *y, double *dfdy, double *ft) {
    (void)ctx;
    (void)y;
    dfdy[0] = 0.0;
    ft[0] = t < 1.0 ? -1.0 : 0.0;
    return 0;
}

static int ramp_indicators(void *ctx, double t, const double *y, double *z) {
    (void)ctx;
    z[0] = 1.0 - t;
    z[1] = y[0] - 0.25;
    return 0;
}

static double event_times[2];
static size_t n_events;

static void record_event(void *ctx, double t) {
    (void)ctx;
    if (n_events < 2) event_times[n_events] = t;
    n_events++;
}

static Rodas4Problem problem(size_t n, Rodas4Rhs rhs, Rodas4Jacobian jacobian) {
    Rodas4Problem p;
    memset(&p, 0, sizeof p);
    p.n = n;
    p.rhs = rhs;
    p.jacobian = jacobian;
    p.rtol = 1e-6;
    p.atol = 1e-9;
    p.nominal = unit_nominal;
    p.max_steps = 100000;
    p.work = work;
    p.pivot = pivot;
    return p;
}

static int order(void) {
    const Rodas4Problem p1 = problem(1, decay, decay_jacobian);
    const Rodas4Problem p2 = problem(2, nonlinear, nonlinear_jacobian);
    int n;
    for (n = 10; n <= 160; n *= 2) {
        const double h = 1.0 / n;
        double y1[1] = {1.0}, y2[2] = {1.0, 1.0};
        Rodas4Stats stats;
        int k;
        memset(&stats, 0, sizeof stats);
        for (k = 0; k < n; k++) {
            if (rodas4_fixed_step(&p1, &stats, k * h, h, y1) != 0 ||
                rodas4_fixed_step(&p2, &stats, k * h, h, y2) != 0) {
                return 1;
            }
        }
        printf("decay %d %.17g\n", n, fabs(y1[0] - exp(-1.0)));
        printf("nonlinear %d %.17g\n", n,
               fmax(fabs(y2[0] - exp(sin(1.0))), fabs(y2[1] - 0.5)));
    }
    return 0;
}

static int stiff(void) {
    const Rodas4Problem p = problem(MAX_N, prothero, prothero_jacobian);
    double y[MAX_N] = {0.0}, t = 0.0, h = 0.0, err = 0.0;
    char msg[256];
    Rodas4Stats stats;
    int call;
    size_t k;
    memset(&stats, 0, sizeof stats);
    for (call = 1; call <= 1000; call++) {
        if (rodas4_integrate(&p, &h, &stats, &t, call * 1e-3, y, msg, sizeof msg) != 0) {
            printf("failure %s\n", msg);
            return 1;
        }
    }
    for (k = 0; k < MAX_N; k++) err = fmax(err, fabs(y[k] - cos(t)));
    printf("calls 1000\naccepted %lu\nrejected %lu\nerror %.17g\n", stats.accepted,
           stats.rejected, err);
    return 0;
}

static int kink(void) {
    Rodas4Problem p = problem(1, ramp, ramp_jacobian);
    double y[1] = {0.0}, t = 0.0, h = 0.0;
    char msg[256];
    Rodas4Stats stats;
    memset(&stats, 0, sizeof stats);
    p.nz = 2;
    p.indicators = ramp_indicators;
    p.on_event = record_event;
    if (rodas4_integrate(&p, &h, &stats, &t, 2.0, y, msg, sizeof msg) != 0) {
        printf("failure %s\n", msg);
        return 1;
    }
    printf("events %lu\nfirst %.17g\nsecond %.17g\nerror %.17g\n", stats.events,
           event_times[0], event_times[1], fabs(y[0] - 0.5));
    return 0;
}

int main(int argc, char **argv) {
    if (argc == 2 && strcmp(argv[1], "order") == 0) return order();
    if (argc == 2 && strcmp(argv[1], "stiff") == 0) return stiff();
    if (argc == 2 && strcmp(argv[1], "kink") == 0) return kink();
    fprintf(stderr, "usage: %s order|stiff|kink\n", argv[0]);
    return 2;
}
