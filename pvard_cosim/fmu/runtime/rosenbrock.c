#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#include "rosenbrock.h"

#define STAGES 6

/* KPP Rodas4; A and C are strictly lower triangular, stored row-wise: stage s (0-based) uses
 * the s entries starting at s*(s-1)/2. */
static const double ALPHA[STAGES] = {0.0, 0.386, 0.210, 0.630, 1.0, 1.0};
static const double GAMMA[STAGES] = {0.25, -0.1043, 0.1035, -0.0362, 0.0, 0.0};
static const double A[15] = {
    1.544, 0.9466785280815826, 0.2557011698983284, 3.314825187068521, 2.896124015972201,
    0.9986419139977817, 1.221224509226641, 6.019134481288629, 12.53708332932087,
    -0.687886036105895, 1.221224509226641, 6.019134481288629, 12.53708332932087,
    -0.687886036105895, 1.0};
static const double C[15] = {
    -5.6688, -2.430093356833875, -0.2063599157091915, -0.1073529058151375, -9.594562251023355,
    -20.47028614809616, 7.496443313967647, -10.24680431464352, -33.99990352819905,
    11.7089089320616, 8.083246795921522, -7.981132988064893, -31.52159432874371,
    16.31930543123136, -6.058818238834054};
static const double M[STAGES] = {
    1.221224509226641, 6.019134481288629, 12.53708332932087, -0.687886036105895, 1.0, 1.0};
static const double E[STAGES] = {0.0, 0.0, 0.0, 0.0, 0.0, 1.0};
static const double ORDER = 4.0; /* local order of the error estimate */

static const double SAFETY = 0.9, FAC_MIN = 0.2, FAC_MAX = 6.0;
/* The step ends at tend when it would leave less than this fraction of h. */
static const double STRETCH = 1.0001;

typedef struct {
    double *f0, *ft, *jac, *g, *k, *ystage, *ynew, *err, *z0, *z1;
} Work;

typedef enum { FAIL_NONE, FAIL_RHS, FAIL_JACOBIAN, FAIL_INDICATORS, FAIL_SMALL, FAIL_MANY } Failure;

static const char *const FAILURE_TEXT[] = {
    "", "the state derivatives are not finite", "the Jacobian is not finite",
    "the event indicators are not finite", "the step size became too small",
    "too many steps"};

static Work split_work(const Rodas4Problem *p) {
    const size_t n = p->n;
    double *w = p->work;
    Work v;
    v.f0 = w;     w += n;
    v.ft = w;     w += n;
    v.jac = w;    w += n * n;
    v.g = w;      w += n * n;
    v.k = w;      w += STAGES * n;
    v.ystage = w; w += n;
    v.ynew = w;   w += n;
    v.err = w;    w += n;
    v.z0 = w;     w += p->nz;
    v.z1 = w;
    return v;
}

static bool all_finite(const double *x, size_t n) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (!isfinite(x[i])) return false;
    }
    return true;
}

/* In-place LU decomposition with partial pivoting of the row-major n x n matrix a. */
static int lu_factor(double *a, size_t *pivot, size_t n) {
    size_t i, j, k;
    for (k = 0; k < n; k++) {
        size_t p = k;
        for (i = k + 1; i < n; i++) {
            if (fabs(a[i * n + k]) > fabs(a[p * n + k])) p = i;
        }
        pivot[k] = p;
        if (a[p * n + k] == 0.0 || !isfinite(a[p * n + k])) return -1;
        if (p != k) {
            for (j = 0; j < n; j++) {
                const double tmp = a[k * n + j];
                a[k * n + j] = a[p * n + j];
                a[p * n + j] = tmp;
            }
        }
        for (i = k + 1; i < n; i++) {
            const double l = a[i * n + k] /= a[k * n + k];
            for (j = k + 1; j < n; j++) a[i * n + j] -= l * a[k * n + j];
        }
    }
    return 0;
}

static void lu_solve(const double *a, const size_t *pivot, size_t n, double *b) {
    size_t i, j, k;
    for (k = 0; k < n; k++) {
        const double tmp = b[k];
        b[k] = b[pivot[k]];
        b[pivot[k]] = tmp;
    }
    for (i = 1; i < n; i++) {
        for (j = 0; j < i; j++) b[i] -= a[i * n + j] * b[j];
    }
    for (i = n; i-- > 0;) {
        for (j = i + 1; j < n; j++) b[i] -= a[i * n + j] * b[j];
        b[i] /= a[i * n + i];
    }
}

/* f, the Jacobian and f_t at the step start: once per step, reused by rejected attempts. */
static Failure prepare(const Rodas4Problem *p, const Work *w, Rodas4Stats *stats, double t,
                       const double *y) {
    const size_t n = p->n;
    stats->evaluations++;
    if (p->rhs(p->ctx, t, y, w->f0) != 0 || !all_finite(w->f0, n)) return FAIL_RHS;
    if (p->jacobian(p->ctx, t, y, w->jac, w->ft) != 0 || !all_finite(w->jac, n * n) ||
        !all_finite(w->ft, n)) {
        return FAIL_JACOBIAN;
    }
    return FAIL_NONE;
}

/* One Rosenbrock step of size h from (t, y) into w->ynew with the error estimate w->err. */
static int attempt(const Rodas4Problem *p, const Work *w, Rodas4Stats *stats, double t,
                   double h, const double *y) {
    const size_t n = p->n;
    size_t i, j, s;

    for (i = 0; i < n * n; i++) w->g[i] = -w->jac[i];
    for (i = 0; i < n; i++) w->g[i * n + i] += 1.0 / (h * GAMMA[0]);
    if (lu_factor(w->g, p->pivot, n) != 0) return -1;

    for (s = 0; s < STAGES; s++) {
        const size_t row = s > 0 ? s * (s - 1) / 2 : 0;
        double *ks = w->k + s * n;
        if (s == 0) {
            memcpy(ks, w->f0, n * sizeof(double));
        } else {
            memcpy(w->ystage, y, n * sizeof(double));
            for (j = 0; j < s; j++) {
                for (i = 0; i < n; i++) w->ystage[i] += A[row + j] * w->k[j * n + i];
            }
            stats->evaluations++;
            if (p->rhs(p->ctx, t + ALPHA[s] * h, w->ystage, ks) != 0) return -1;
        }
        for (j = 0; j < s; j++) {
            for (i = 0; i < n; i++) ks[i] += C[row + j] / h * w->k[j * n + i];
        }
        if (GAMMA[s] != 0.0) {
            for (i = 0; i < n; i++) ks[i] += h * GAMMA[s] * w->ft[i];
        }
        lu_solve(w->g, p->pivot, n, ks);
    }

    for (i = 0; i < n; i++) {
        w->ynew[i] = y[i];
        w->err[i] = 0.0;
        for (s = 0; s < STAGES; s++) {
            w->ynew[i] += M[s] * w->k[s * n + i];
            w->err[i] += E[s] * w->k[s * n + i];
        }
    }
    return 0;
}

/* RMS of the error scaled by atol*nominal + rtol*max(|y0|, |y1|); HUGE_VAL when not finite. */
static double error_norm(const Rodas4Problem *p, const double *y0, const Work *w) {
    double sum = 0.0;
    size_t i;
    for (i = 0; i < p->n; i++) {
        const double scale = p->atol * p->nominal[i] + p->rtol * fmax(fabs(y0[i]), fabs(w->ynew[i]));
        const double e = w->err[i] / scale;
        sum += e * e;
    }
    sum = sqrt(sum / (double)p->n);
    return isfinite(sum) ? sum : HUGE_VAL;
}

/* Hairer's simple estimate h = 0.01*|y|/|f| in the scaled norm, bounded by the interval. */
static double initial_step(const Rodas4Problem *p, const Work *w, const double *y,
                           double interval) {
    double d0 = 0.0, d1 = 0.0, h;
    size_t i;
    for (i = 0; i < p->n; i++) {
        const double scale = p->atol * p->nominal[i] + p->rtol * fabs(y[i]);
        d0 += (y[i] / scale) * (y[i] / scale);
        d1 += (w->f0[i] / scale) * (w->f0[i] / scale);
    }
    d0 = sqrt(d0 / (double)p->n);
    d1 = sqrt(d1 / (double)p->n);
    h = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    return fmin(h, interval);
}

/* Does an indicator change sign from z0 to z1? theta: smallest secant fraction of the step. */
static bool crossing(const double *z0, const double *z1, size_t nz, double *theta) {
    bool found = false;
    size_t k;
    *theta = 1.0;
    for (k = 0; k < nz; k++) {
        if ((z0[k] < 0.0 && z1[k] > 0.0) || (z0[k] > 0.0 && z1[k] < 0.0)) {
            *theta = fmin(*theta, z0[k] / (z0[k] - z1[k]));
            found = true;
        }
    }
    return found;
}

static int indicators(const Rodas4Problem *p, double t, const double *y, double *z) {
    if (p->nz == 0) return 0;
    return p->indicators(p->ctx, t, y, z) != 0 || !all_finite(z, p->nz);
}

/* Attempts steps from (*t, y) until one is accepted; updates *t, y, w->z0 and *h. */
static Failure advance(const Rodas4Problem *p, const Work *w, Rodas4Stats *stats, double *t,
                       double tend, double tol_event, double *h, double *y,
                       unsigned long *attempts) {
    const double hmin = 10.0 * DBL_EPSILON * fmax(fabs(*t), fabs(tend));
    bool rejected = false, locating = false;

    for (;;) {
        /* While locating, the step must not be stretched back over the crossing. */
        const bool last = *t + (locating ? 1.0 : STRETCH) * *h >= tend;
        const double hs = last ? tend - *t : *h;
        double err, fac, theta;
        bool crossed;

        if (++*attempts > p->max_steps) return FAIL_MANY;
        if (hs < hmin) return FAIL_SMALL;

        err = attempt(p, w, stats, *t, hs, y) == 0 ? error_norm(p, y, w) : HUGE_VAL;
        fac = err > 0.0 ? fmin(FAC_MAX, fmax(FAC_MIN, SAFETY * pow(err, -1.0 / ORDER))) : FAC_MAX;
        if (err <= 1.0 && indicators(p, *t + hs, w->ynew, w->z1) != 0) {
            err = HUGE_VAL;
            fac = FAC_MIN;
        }
        if (err > 1.0) {
            *h = hs * fac;
            rejected = true;
            stats->rejected++;
            continue;
        }

        crossed = crossing(w->z0, w->z1, p->nz, &theta);
        if (crossed && (1.0 - theta) * hs > tol_event) {
            /* Secant estimate, enlarged so that the retry ends just past the crossing. */
            *h = theta * hs + 0.5 * tol_event;
            rejected = locating = true;
            stats->rejected++;
            continue;
        }

        *t = last ? tend : *t + hs;
        memcpy(y, w->ynew, p->n * sizeof(double));
        memcpy(w->z0, w->z1, p->nz * sizeof(double));
        stats->accepted++;
        if (crossed) {
            stats->events++;
            if (p->on_event) p->on_event(p->ctx, *t);
        }
        if (p->on_step) p->on_step(p->ctx, *t, y);
        if (rejected || crossed) {
            *h = fmin(hs * fac, hs);
        } else if (last) {
            *h = fmax(hs * fac, *h); /* a step shortened to reach tend does not shrink h */
        } else {
            *h = hs * fac;
        }
        return FAIL_NONE;
    }
}

static int fail(char *msg, size_t size, double t, Failure reason) {
    snprintf(msg, size, "at t = %.17g, %s", t, FAILURE_TEXT[reason]);
    return -1;
}

static int euler(const Rodas4Problem *p, const Work *w, Rodas4Stats *stats, double t, double h,
                 double *y) {
    size_t k;
    stats->evaluations++;
    if (p->rhs(p->ctx, t, y, w->f0) != 0 || !all_finite(w->f0, p->n)) return -1;
    for (k = 0; k < p->n; k++) y[k] += h * w->f0[k];
    return 0;
}

int rodas4_integrate(const Rodas4Problem *p, double *h, Rodas4Stats *stats, double *t,
                     double tend, double *y, char *msg, size_t size) {
    const Work w = split_work(p);
    /* Kinks are located to the clock's resolution, whatever the interval: a force that jumps
       there (the rubbers' at lift-off) then acts on the wrong side for no measurable time, so
       that runs from neighbouring states differ smoothly across it (shooting differentiates
       them), and the result does not depend on where the communication points fall. */
    const double tol_event = fmax(1e-15, 100.0 * DBL_EPSILON * fmax(fabs(*t), fabs(tend)));
    unsigned long attempts = 0;

    if (p->n == 0) {
        *t = tend;
        return 0;
    }
    if (indicators(p, *t, y, w.z0) != 0) return fail(msg, size, *t, FAIL_INDICATORS);

    while (*t < tend) {
        Failure f;
        /* What is left is below the clock's resolution (a master that sums t += h ends ~1e-17 s
           short; a step of 5e-324 s from t = 0): too short for an implicit step, whose 1/h
           overflows, and so short that an explicit Euler step is exact to round-off. */
        if (tend - *t <= 10.0 * DBL_EPSILON * fmax(1.0, fmax(fabs(*t), fabs(tend)))) {
            if (euler(p, &w, stats, *t, tend - *t, y) != 0) return fail(msg, size, *t, FAIL_RHS);
            *t = tend;
            break;
        }
        f = prepare(p, &w, stats, *t, y);
        if (f == FAIL_NONE) {
            if (!(*h > 0.0)) *h = initial_step(p, &w, y, tend - *t);
            f = advance(p, &w, stats, t, tend, tol_event, h, y, &attempts);
        }
        if (f != FAIL_NONE) return fail(msg, size, *t, f);
    }
    return 0;
}

int rodas4_fixed_step(const Rodas4Problem *p, Rodas4Stats *stats, double t, double h,
                      double *y) {
    const Work w = split_work(p);
    if (prepare(p, &w, stats, t, y) != FAIL_NONE || attempt(p, &w, stats, t, h, y) != 0) {
        return -1;
    }
    memcpy(y, w.ynew, p->n * sizeof(double));
    stats->accepted++;
    return 0;
}
