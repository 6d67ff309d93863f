/* Scalar root finding for the implicit calculated parameters of a model (static deflections). */
#include <math.h>
#include "model.h"

#define MAX_EXPANSIONS 200
#define MAX_ITERATIONS 200

/* Expand [lo, hi] geometrically around guess until f changes sign. */
static int bracket(ScalarResidual f, const ModelData *m, double guess, double *lo, double *flo,
                   double *hi, double *fhi) {
    double slope, step = fabs(guess) > 0 ? fabs(guess) * 1e-3 : 1e-9;
    int k;
    *lo = *hi = guess;
    *flo = *fhi = f(m, guess, &slope);
    if (!isfinite(*flo)) return 1;
    for (k = 0; k < MAX_EXPANSIONS && *flo * *fhi > 0; k++) {
        *lo = guess - step;
        *hi = guess + step;
        *flo = f(m, *lo, &slope);
        *fhi = f(m, *hi, &slope);
        if (!isfinite(*flo) || !isfinite(*fhi)) return 1;
        step *= 1.6;
    }
    return *flo * *fhi > 0;
}

int solve_scalar(ScalarResidual f, const ModelData *m, double guess, double *root) {
    double lo, hi, flo, fhi, x, fx, slope;
    int k;
    if (bracket(f, m, guess, &lo, &flo, &hi, &fhi)) return 1;
    if (flo == 0) { *root = lo; return 0; }
    if (fhi == 0) { *root = hi; return 0; }
    if (flo > 0) { double t = lo; lo = hi; hi = t; }  /* now f(lo) < 0 < f(hi) */
    x = 0.5 * (lo + hi);
    for (k = 0; k < MAX_ITERATIONS; k++) {
        double next;
        fx = f(m, x, &slope);
        if (!isfinite(fx)) return 1;
        if (fx == 0) break;
        if (fx < 0) lo = x; else hi = x;
        next = slope != 0 ? x - fx / slope : 0.5 * (lo + hi);
        /* Newton when it stays inside the bracket, bisection otherwise */
        if (!(next > fmin(lo, hi) && next < fmax(lo, hi))) next = 0.5 * (lo + hi);
        if (fabs(next - x) <= 1e-15 * fmax(1.0, fabs(x)) || fabs(hi - lo) <= 1e-15 * fmax(1.0, fabs(x))) {
            x = next;
            break;
        }
        x = next;
    }
    *root = x;
    return 0;
}
