/* RODAS4: an L-stable, stiffly accurate Rosenbrock method of order 4 (embedded order 3) with
 * step-size control and location of kinks (sign changes of event indicators).
 * Hairer & Wanner, Solving ODEs II, section IV.7; coefficients in the KPP formulation
 * (Sandu et al., Atmos. Environ. 31, 1997).
 *
 * The integrator allocates nothing: the caller provides the work arrays. */
#ifndef PVARD_ROSENBROCK_H
#define PVARD_ROSENBROCK_H

#include <stddef.h>

/* Number of doubles of Rodas4Problem.work for n states and nz event indicators. */
#define RODAS4_WORK_SIZE(n, nz) (2 * (n) * (n) + 11 * (n) + 2 * (nz) + 1)

/* Callbacks return 0 on success, nonzero when a value could not be computed (e.g. NaN). */
typedef int (*Rodas4Rhs)(void *ctx, double t, const double *y, double *f);
/* dfdy: n*n, row-major; ft: partial derivative of f with respect to t (inputs included). */
typedef int (*Rodas4Jacobian)(void *ctx, double t, const double *y, double *dfdy, double *ft);
typedef int (*Rodas4Indicators)(void *ctx, double t, const double *y, double *z);
typedef void (*Rodas4EventHook)(void *ctx, double t);
typedef void (*Rodas4StepHook)(void *ctx, double t, const double *y);

typedef struct {
    size_t n, nz;
    void *ctx;
    Rodas4Rhs rhs;
    Rodas4Jacobian jacobian;
    Rodas4Indicators indicators; /* may be NULL when nz == 0 */
    Rodas4EventHook on_event;    /* may be NULL; called once per located event */
    Rodas4StepHook on_step;      /* may be NULL; called at the end of every accepted step (just
                                  * past a located event: the values after its kink) */
    double rtol, atol;
    const double *nominal;       /* n entries: the absolute tolerance of y_k is atol*nominal[k] */
    unsigned long max_steps;     /* attempted steps per call of rodas4_integrate */
    double *work;                /* RODAS4_WORK_SIZE(n, nz) doubles */
    size_t *pivot;               /* n entries */
} Rodas4Problem;

typedef struct {
    unsigned long accepted, rejected, evaluations, events;
} Rodas4Stats;

/* Integrates y from *t to tend. *h is the step-size memory (in: proposal, 0 to estimate one;
 * out: proposal for the next call). Returns 0 on success; otherwise *t and y hold the last
 * accepted point and msg says "at t = ..., <reason>". */
int rodas4_integrate(const Rodas4Problem *p, double *h, Rodas4Stats *stats, double *t,
                     double tend, double *y, char *msg, size_t size);

/* One step of fixed size h without error control or event location (for order tests).
 * Returns 0 on success. */
int rodas4_fixed_step(const Rodas4Problem *p, Rodas4Stats *stats, double t, double h,
                      double *y);

#endif
