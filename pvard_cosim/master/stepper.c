/* The stepping loop of the co-simulation masters, in C.
 *
 * Python (fmpy) loads, instantiates and initialises the FMUs; this library is handed their
 * fmi2 function pointers and runs the macro steps: one fmi2SetReal, fmi2SetRealInputDerivatives,
 * fmi2DoStep and fmi2GetReal per FMU and pass, every value checked, the accepted steps
 * recorded. It knows FMI and linear algebra, nothing of drilling.
 *
 * Signals: y holds every coupled output (unit by unit) followed by the recorded-only values;
 * u holds every coupled input, u[k] = sign[k] * y[source[k]] + offset[k]. A bond pairs a velocity link
 * and a force link of one connection; the power each side of it sees must agree (ECCO's
 * energy residual, Sadjina et al. 2017).
 *
 * Masters (kind):
 *   JACOBI        every unit steps on the inputs at t (held, or extrapolated with the output
 *                 derivatives at t): what libcosim's fixed-step algorithm does.
 *   GAUSS_SEIDEL  units step in the given order; an input whose source already stepped is
 *                 held at its value at t + h (semi-implicit Euler: an oscillation keeps its
 *                 energy), the others at t.
 *   IJCSA         interface-Jacobian coupling (Sicklinger et al. 2014): inputs are ramps
 *                 towards unknown end values U; the end values solve U = L Y(U) by Newton's
 *                 method with the step sensitivities S = dY/dU measured by finite
 *                 differences (rollback through FMU states) only when the iteration stops
 *                 contracting. Sources (units whose outputs ignore their inputs) step once.
 *                 A step whose iteration does not converge (or whose FMU refuses it) is
 *                 rolled back and halved; the step grows back by doubling.
 *
 * Build: a plain shared library (no Python API), loaded with ctypes. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2FunctionTypes.h"

#if defined(_WIN32)
#define API __declspec(dllexport)
#else
#define API __attribute__((visibility("default")))
#endif

enum { JACOBI = 0, GAUSS_SEIDEL = 1, IJCSA = 2 };

/* Return codes of stepper_run and the failure kinds */
enum { DONE = 0, FULL = 1, FMI_ERROR = -1, DIVERGED = -2, NO_CONVERGENCE = -3, BAD_CALL = -4 };

/* Coupled values beyond this many SI units (m/s, N) are a blow-up, not drilling. */
#define RUNAWAY 1e9
/* Newton passes per attempt of a step before it is halved. */
#define MAX_PASSES 8
/* The iteration "stops contracting" when a pass reduces the residual by less than this. */
#define CONTRACTION 0.2
/* Accepted steps in a row before a halved step doubles again. */
#define GROW_AFTER 4
/* Halvings of the largest step before a step that does not converge is given up. */
#define LEVELS 24
/* Absolute floor of the coupling tolerance, in SI units (m/s or N). */
#define ATOL 1e-12
/* Recorded per bond, cumulative [J]: the |residual| (what both sides received together at the
 * step ends: zero for a perfect exchange), the energy carried (into the side giving the velocity,
 * or from a source into the system) and its absolute value. */
#define ENERGIES 3

#define LOG_LINES 4  /* an FMU's cause often comes a line or two before its last word */

typedef struct {
    char message[LOG_LINES][512];  /* message k is in [k % LOG_LINES] */
    unsigned long count;
} Log;

/* The FMUs' logger: formats the message into the Log its componentEnvironment points to, so
 * that every instance keeps its own last LOG_LINES messages. */
API void stepper_logger(fmi2ComponentEnvironment environment, fmi2String instance,
                        fmi2Status status, fmi2String category, fmi2String message, ...) {
    Log *log = (Log *)environment;
    va_list args;
    (void)instance;
    (void)status;
    (void)category;
    if (!log || !message) return;
    va_start(args, message);
    vsnprintf(log->message[log->count % LOG_LINES], sizeof log->message[0], message, args);
    va_end(args);
    log->count++;
}

/* The fmi2 functions of one FMU that the loop calls (Python fills this from the loaded library). */
typedef struct {
    fmi2DoStepTYPE *do_step;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2SetRealInputDerivativesTYPE *set_input_derivatives;
    fmi2GetRealOutputDerivativesTYPE *get_output_derivatives;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
} Functions;

typedef struct {
    fmi2Component c;
    Functions f;
    fmi2FMUstate state;
    size_t ny, nr, nu;             /* coupled outputs, recorded-only values, inputs */
    size_t y0, r0, u0;             /* offsets into y (outputs), y + ny_all (recorded), u */
    fmi2ValueReference *read_vr;   /* ny + nr: outputs, then recorded-only values */
    fmi2ValueReference *u_vr;
    fmi2Integer *orders;           /* max(nu, ny) ones: first derivatives */
    double *read;                  /* ny + nr: what one fmi2GetReal returns */
    int source;                    /* outputs independent of the inputs */
    int interpolates;              /* takes fmi2SetRealInputDerivatives (canInterpolateInputs) */
    int stepped;                   /* in this pass (Gauss-Seidel) */
    unsigned long do_steps;
} Unit;

typedef struct {
    size_t velocity, force;  /* input indices of the two links */
    int source_side;         /* 0: none; 1: the velocity's source unit is the energy source; 2: the force's */
} Bond;

typedef struct {
    size_t n_units, ny, nr, nu, n_bonds, units_set;
    Unit *units;
    size_t *source;          /* nu: the output each input reads */
    double *sign;            /* nu */
    double *offset;          /* nu: an SSP connection's linear transformation, sign * y + offset */
    int *quantity;           /* nu: inputs of one quantity (velocity, force) share their scale */
    size_t *unit_of_output;  /* ny */
    size_t *unit_of_input;   /* nu */
    Bond *bonds;
    size_t *order;           /* n_units: the Gauss-Seidel order */

    int kind, extrapolate;
    /* Time runs on a grid of 2^-LEVELS of the largest step: t = tick * quantum exactly, the
     * step is `stride` ticks (a power of two), halved and doubled on that grid, so a run
     * passes through every multiple of the largest step and of the output interval. */
    double quantum, h_prev, h_prev2, rtol;
    unsigned long long tick, stride, output_stride;
    unsigned long good_steps;

    double t;
    double *y, *y_new, *dy, *u, *u_prev, *u_prev2, *u_end, *slope, *scale, *given;
    char *at_end;            /* Gauss-Seidel: the input is held at its source's new value */
    size_t nc, *coupled;     /* inputs fed by non-source units: the unknowns of IJCSA */
    double *U, *R, *dU, *S, *A, *y_base;
    size_t *pivot;
    double S_h;              /* the step S was measured at; 0: not measured (S = 0) */
    int have_prev;           /* accepted points behind t: 0, 1 or 2 (u_prev, u_prev2) */

    double *energy;          /* 3 per bond, cumulative: |residual|, energy carried, |energy| carried */
    double *power;           /* n_bonds: the power carried at t */

    unsigned long steps, rejected, passes, jacobians;
    int profiling;           /* time the FMU calls (benchmarks: the loop's own cost is the rest) */
    double fmu_seconds;
    int failure, failed_unit;
    long failed_index;
    double failed_time, failed_value;
    char message[512];
} Stepper;

static void *zeros(size_t n, size_t size) { return calloc(n ? n : 1, size); }

API void stepper_free(Stepper *m);

API Stepper *stepper_new(size_t n_units, size_t ny, size_t nr, size_t nu, size_t n_bonds) {
    Stepper *m = zeros(1, sizeof *m);
    if (!m) return NULL;
    m->n_units = n_units;
    m->ny = ny;
    m->nr = nr;
    m->nu = nu;
    m->n_bonds = n_bonds;
    m->units = zeros(n_units, sizeof *m->units);
    m->source = zeros(nu, sizeof *m->source);
    m->sign = zeros(nu, sizeof *m->sign);
    m->offset = zeros(nu, sizeof *m->offset);
    m->quantity = zeros(nu, sizeof *m->quantity);
    m->unit_of_output = zeros(ny, sizeof *m->unit_of_output);
    m->unit_of_input = zeros(nu, sizeof *m->unit_of_input);
    m->bonds = zeros(n_bonds, sizeof *m->bonds);
    m->order = zeros(n_units, sizeof *m->order);
    m->y = zeros(ny + nr, sizeof(double));
    m->y_new = zeros(ny + nr, sizeof(double));
    m->y_base = zeros(ny + nr, sizeof(double));
    m->dy = zeros(ny, sizeof(double));
    m->u = zeros(nu, sizeof(double));
    m->u_prev = zeros(nu, sizeof(double));
    m->u_prev2 = zeros(nu, sizeof(double));
    m->u_end = zeros(nu, sizeof(double));
    m->slope = zeros(nu, sizeof(double));
    m->given = zeros(nu, sizeof(double));
    m->at_end = zeros(nu, sizeof(char));
    m->scale = zeros(nu, sizeof(double));
    m->coupled = zeros(nu, sizeof *m->coupled);
    m->U = zeros(nu, sizeof(double));
    m->R = zeros(nu, sizeof(double));
    m->dU = zeros(nu, sizeof(double));
    m->S = zeros(ny * nu, sizeof(double));
    m->A = zeros(nu * nu, sizeof(double));
    m->pivot = zeros(nu, sizeof *m->pivot);
    m->energy = zeros(ENERGIES * n_bonds, sizeof(double));
    m->power = zeros(n_bonds, sizeof(double));
    m->failed_unit = -1;
    m->failed_index = -1;
    if (!m->units || !m->source || !m->sign || !m->offset || !m->quantity || !m->unit_of_output || !m->unit_of_input ||
        !m->bonds || !m->order || !m->y || !m->y_new || !m->y_base || !m->dy || !m->u || !m->u_prev ||
        !m->u_prev2 || !m->u_end || !m->slope || !m->given || !m->at_end || !m->scale || !m->coupled || !m->U || !m->R || !m->dU ||
        !m->S || !m->A || !m->pivot || !m->energy || !m->power) {
        stepper_free(m);
        return NULL;
    }
    return m;
}

API void stepper_free(Stepper *m) {
    size_t k;
    if (!m) return;
    for (k = 0; k < m->units_set; k++) {
        Unit *x = &m->units[k];
        if (x->state && x->f.free_state) x->f.free_state(x->c, &x->state);
        free(x->read_vr);
        free(x->u_vr);
        free(x->orders);
        free(x->read);
    }
    free(m->units); free(m->source); free(m->sign); free(m->offset); free(m->quantity); free(m->unit_of_output); free(m->unit_of_input);
    free(m->bonds);
    free(m->order); free(m->y); free(m->y_new); free(m->y_base); free(m->dy); free(m->u);
    free(m->u_prev); free(m->u_prev2); free(m->u_end); free(m->slope); free(m->given); free(m->at_end);
    free(m->scale); free(m->coupled);
    free(m->U); free(m->R); free(m->dU); free(m->S); free(m->A);
    free(m->pivot); free(m->power); free(m->energy);
    free(m);
}

static int bad_call(Stepper *m, const char *what) {
    snprintf(m->message, sizeof m->message, "%s", what);
    return m->failure = BAD_CALL;
}

/* Unit k (given in order, 0, 1, ...): its component, fmi2 functions, coupled outputs,
 * recorded-only values and inputs; `source`: its outputs ignore its inputs. */
API int stepper_set_unit(Stepper *m, size_t k, void *component, const Functions *functions,
                         size_t ny, const unsigned *y_vr, size_t nr, const unsigned *r_vr,
                         size_t nu, const unsigned *u_vr, int source, int interpolates) {
    Unit *x;
    size_t j;
    if (k != m->units_set || k >= m->n_units) return bad_call(m, "units must be set in order");
    x = &m->units[k];
    x->c = component;
    x->f = *functions;
    x->ny = ny;
    x->nr = nr;
    x->nu = nu;
    x->y0 = k ? m->units[k - 1].y0 + m->units[k - 1].ny : 0;
    x->r0 = k ? m->units[k - 1].r0 + m->units[k - 1].nr : 0;
    x->u0 = k ? m->units[k - 1].u0 + m->units[k - 1].nu : 0;
    if (x->y0 + ny > m->ny || x->r0 + nr > m->nr || x->u0 + nu > m->nu) {
        return bad_call(m, "more outputs, recorded values or inputs than declared");
    }
    x->read_vr = zeros(ny + nr, sizeof *x->read_vr);
    x->u_vr = zeros(nu, sizeof *x->u_vr);
    x->orders = zeros(nu > ny ? nu : ny, sizeof *x->orders);
    x->read = zeros(ny + nr, sizeof(double));
    if (!x->read_vr || !x->u_vr || !x->orders || !x->read) return bad_call(m, "out of memory");
    for (j = 0; j < ny; j++) {
        x->read_vr[j] = y_vr[j];
        x->orders[j] = 1;
        m->unit_of_output[x->y0 + j] = k;
    }
    for (j = 0; j < nr; j++) x->read_vr[ny + j] = r_vr[j];
    for (j = 0; j < nu; j++) {
        x->u_vr[j] = u_vr[j];
        x->orders[j] = 1;
        m->unit_of_input[x->u0 + j] = k;
    }
    x->source = source;
    x->interpolates = interpolates;
    m->units_set++;
    return 0;
}

/* Input `input` reads `sign` times output `output` plus `offset`; `quantity` tells which inputs
 * measure the same physical quantity (their tolerances scale with the largest of them). */
API void stepper_set_link(Stepper *m, size_t input, size_t output, double sign, double offset, int quantity) {
    m->source[input] = output;
    m->sign[input] = sign;
    m->offset[input] = offset;
    m->quantity[input] = quantity;
}

/* The force on the side that gives it, from the outputs y: its force output when the link
 * flips it (flows sum to zero: sign -1), minus its output when that is already the reaction
 * the other side takes as it is (sign +1). */
static double acting_force(const Stepper *m, const Bond *b, const double *y) {
    return -m->sign[b->force] * y[m->source[b->force]];
}

/* The value input k reads from the outputs y. */
static double linked(const Stepper *m, size_t k, const double *y) { return m->sign[k] * y[m->source[k]] + m->offset[k]; }

/* A bond: its velocity and force inputs, and which side is the system's energy source (a role
 * of the system's, not read from the FMUs: 0 none, 1 the velocity's, 2 the force's). */
API void stepper_set_bond(Stepper *m, size_t k, size_t velocity_input, size_t force_input, int source_side) {
    m->bonds[k].velocity = velocity_input;
    m->bonds[k].force = force_input;
    m->bonds[k].source_side = source_side;
}

/* kind, the (largest) step, the output interval (a multiple of the step: a row is recorded
 * at each multiple of it), the relative tolerance of the coupled values (IJCSA),
 * extrapolation from the output derivatives (Jacobi, Gauss-Seidel), the Gauss-Seidel order. */
API int stepper_configure(Stepper *m, int kind, double step, unsigned long steps_per_output,
                          double rtol, int extrapolate, const size_t *order) {
    size_t k;
    if (m->units_set != m->n_units) return bad_call(m, "set every unit before configuring");
    if (kind < JACOBI || kind > IJCSA) return bad_call(m, "unknown master kind");
    if (!(step > 0.0) || !isfinite(step)) return bad_call(m, "the step must be positive");
    if (steps_per_output < 1) return bad_call(m, "the output interval must be at least one step");
    m->kind = kind;
    m->quantum = ldexp(step, -LEVELS);
    m->stride = 1ULL << LEVELS;
    m->output_stride = steps_per_output * m->stride;
    m->rtol = rtol;
    m->extrapolate = extrapolate;
    for (k = 0; k < m->n_units; k++) m->order[k] = order ? order[k] : k;
    m->nc = 0;
    for (k = 0; k < m->nu; k++) {  /* a source's own inputs change nothing: not unknowns */
        if (!m->units[m->unit_of_output[m->source[k]]].source && !m->units[m->unit_of_input[k]].source) {
            m->coupled[m->nc++] = k;
        }
    }
    return 0;
}

/* --- failures ------------------------------------------------------------------------- */

/* The failing function fills in what failed; stepper_run makes the failure final. */
static int fail_fmi(Stepper *m, size_t unit, const char *call, double t) {
    m->failed_unit = (int)unit;
    m->failed_time = t;
    snprintf(m->message, sizeof m->message, "%s failed at t = %.9g s", call, t);
    return FMI_ERROR;
}

/* --- one unit ------------------------------------------------------------------------- */

/* Inputs of x over the step: value u at t, a ramp to u_end at t + h. (A ramp keeps the
 * implicit coupling A-stable, like the trapezoidal rule: across the rigid string's 1060 rad/s
 * boundary a parabola through the previous point as well blows up from h = 0.5 ms.) */
static int set_inputs(Stepper *m, size_t k, double h) {
    Unit *x = &m->units[k];
    size_t j;
    if (!x->nu) return 0;
    for (j = x->u0; j < x->u0 + x->nu; j++) {
        m->given[j] = m->at_end[j] ? m->u_end[j] : m->u[j];
        m->slope[j] = m->at_end[j] ? 0.0 : (m->u_end[j] - m->u[j]) / h;
    }
    if (x->f.set_real(x->c, x->u_vr, x->nu, m->given + x->u0) > fmi2Warning) {
        return fail_fmi(m, k, "fmi2SetReal", m->t);
    }
    /* an FMU that cannot interpolate its inputs holds them at their value at t */
    if (x->interpolates && x->f.set_input_derivatives(x->c, x->u_vr, x->nu, x->orders, m->slope + x->u0) > fmi2Warning) {
        return fail_fmi(m, k, "fmi2SetRealInputDerivatives", m->t);
    }
    return 0;
}

/* Reads x's outputs and recorded values into y_new; a non-finite or runaway output diverged. */
static int read_unit(Stepper *m, size_t k, double t) {
    Unit *x = &m->units[k];
    double *values = m->y_new, *read = x->read;
    size_t j;
    if (x->f.get_real(x->c, x->read_vr, x->ny + x->nr, read) > fmi2Warning) {
        return fail_fmi(m, k, "fmi2GetReal", t);
    }
    for (j = 0; j < x->ny; j++) {
        const double v = read[j];
        if (!isfinite(v) || fabs(v) > RUNAWAY) {
            m->failed_unit = (int)k;
            m->failed_index = (long)(x->y0 + j);
            m->failed_time = t;
            m->failed_value = v;
            snprintf(m->message, sizeof m->message, "an output is %g at t = %.9g s", v, t);
            return DIVERGED;
        }
        values[x->y0 + j] = v;
    }
    for (j = 0; j < x->nr; j++) values[m->ny + x->r0 + j] = read[x->ny + j];
    return 0;
}

static double clock_now(const Stepper *m) {
    struct timespec now;
    if (!m->profiling || !timespec_get(&now, TIME_UTC)) return 0.0;
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}

static void clock_add(Stepper *m, double since) {
    if (m->profiling) m->fmu_seconds += clock_now(m) - since;
}

static int step_unit(Stepper *m, size_t k, double h) {
    Unit *x = &m->units[k];
    const double since = clock_now(m);
    int status = set_inputs(m, k, h);
    if (!status) {
        x->do_steps++;
        status = x->f.do_step(x->c, m->t, h, fmi2False) > fmi2Warning ? fail_fmi(m, k, "fmi2DoStep", m->t)
                                                                       : read_unit(m, k, m->t + h);
    }
    clock_add(m, since);
    return status;
}

static int save(Stepper *m, size_t k) {
    Unit *x = &m->units[k];
    const double since = clock_now(m);
    const int status = x->f.get_state(x->c, &x->state) > fmi2Warning ? fail_fmi(m, k, "fmi2GetFMUstate", m->t) : 0;
    clock_add(m, since);
    return status;
}

static int restore(Stepper *m, size_t k) {
    Unit *x = &m->units[k];
    const double since = clock_now(m);
    const int status = x->f.set_state(x->c, x->state) > fmi2Warning ? fail_fmi(m, k, "fmi2SetFMUstate", m->t) : 0;
    clock_add(m, since);
    return status;
}

/* --- start and accepted steps ----------------------------------------------------------- */

static void inputs_from(Stepper *m, const double *y, double *u) {
    size_t k;
    for (k = 0; k < m->nu; k++) u[k] = linked(m, k, y);
}

/* Every unit's output derivatives at t into dy (for extrapolation). */
static int read_derivatives(Stepper *m) {
    size_t k;
    for (k = 0; k < m->n_units; k++) {
        Unit *x = &m->units[k];
        if (x->ny && x->f.get_output_derivatives(x->c, x->read_vr, x->ny, x->orders, m->dy + x->y0) > fmi2Warning) {
            return fail_fmi(m, k, "fmi2GetRealOutputDerivatives", m->t);
        }
    }
    return 0;
}

/* The scale of an input: the largest magnitude any input of its quantity has had. */
static void update_scales(Stepper *m) {
    size_t i, j;
    for (i = 0; i < m->nu; i++) {
        for (j = 0; j < m->nu; j++) {
            if (m->quantity[j] == m->quantity[i]) m->scale[i] = fmax(m->scale[i], fabs(m->u[j]));
        }
    }
}

/* Consistent start: exchange until the direct feed-through settles (a chain needs a few). */
API int stepper_start(Stepper *m) {
    size_t k, pass;
    m->t = 0.0;
    m->tick = 0;
    for (k = 0; k < m->n_units; k++) {
        int status = read_unit(m, k, 0.0);
        if (status) return status;
    }
    for (pass = 0; pass <= m->n_units; pass++) {
        int same = 1;
        memcpy(m->y, m->y_new, (m->ny + m->nr) * sizeof(double));
        inputs_from(m, m->y, m->u);
        memcpy(m->u_end, m->u, m->nu * sizeof(double));
        for (k = 0; k < m->n_units; k++) {
            int status = set_inputs(m, k, 1.0);
            if (!status) status = read_unit(m, k, 0.0);
            if (status) return status;
        }
        for (k = 0; k < m->ny + m->nr; k++) same = same && m->y_new[k] == m->y[k];
        if (same) break;
    }
    memcpy(m->y, m->y_new, (m->ny + m->nr) * sizeof(double));
    inputs_from(m, m->y, m->u);
    memset(m->scale, 0, m->nu * sizeof(double));
    update_scales(m);
    for (k = 0; k < m->n_bonds; k++) {
        const Bond *b = &m->bonds[k];
        m->power[k] = b->source_side == 1 ? acting_force(m, b, m->y) * m->u[b->velocity]
                                          : m->u[b->force] * m->y[m->source[b->velocity]];
    }
    return 0;
}

/* The energy each bond carried over the accepted step [t, t + h] (trapezoidal, into the side
 * giving the velocity, or from a source into the system) and its residual: ECCO's power
 * residual (Sadjina et al. 2017) at the end of the step, what the side giving the velocity
 * received (the force input it used, times its velocity) plus what the side giving the force
 * received (its force, times the velocity input it used), which a perfect exchange makes zero.
 * (At t both sides used the same values.) */
static void account_energy(Stepper *m, double h) {
    size_t k;
    for (k = 0; k < m->n_bonds; k++) {
        const Bond *b = &m->bonds[k];
        const double v = m->y_new[m->source[b->velocity]], f = acting_force(m, b, m->y_new);
        const double into_first = m->u_end[b->force] * v, into_second = f * m->u_end[b->velocity];
        const double into = b->source_side == 1 ? into_second : into_first;
        if (b->source_side == 0) m->energy[ENERGIES * k] += 0.5 * h * fabs(into_first + into_second);
        m->energy[ENERGIES * k + 1] += 0.5 * h * (m->power[k] + into);
        m->energy[ENERGIES * k + 2] += 0.5 * h * (fabs(m->power[k]) + fabs(into));
        m->power[k] = into;
    }
}

static int accept(Stepper *m, double h) {
    account_energy(m, h);
    memcpy(m->u_prev2, m->u_prev, m->nu * sizeof(double));
    memcpy(m->u_prev, m->u, m->nu * sizeof(double));
    memcpy(m->y, m->y_new, (m->ny + m->nr) * sizeof(double));
    inputs_from(m, m->y, m->u);
    update_scales(m);
    m->have_prev = m->have_prev < 2 ? m->have_prev + 1 : 2;
    m->h_prev2 = m->h_prev;
    m->h_prev = h;
    m->tick += (unsigned long long)llround(h / m->quantum);
    m->t = m->tick * m->quantum;
    m->steps++;
    return 0;
}

/* --- Jacobi and Gauss-Seidel -------------------------------------------------------------- */

/* End values of inputs not yet known: held, or extrapolated with the output derivatives. */
static int extrapolated_ends(Stepper *m, double h) {
    size_t j;
    int status = m->extrapolate ? read_derivatives(m) : 0;
    for (j = 0; j < m->nu; j++) {
        m->u_end[j] = m->u[j] + (m->extrapolate ? h * m->sign[j] * m->dy[m->source[j]] : 0.0);
    }
    return status;
}

static int explicit_step(Stepper *m, double h) {
    size_t i, j;
    int status = extrapolated_ends(m, h);
    if (status) return status;
    for (i = 0; i < m->n_units; i++) m->units[i].stepped = 0;
    for (i = 0; i < m->n_units; i++) {
        const size_t k = m->kind == GAUSS_SEIDEL ? m->order[i] : i;
        Unit *x = &m->units[k];
        if (m->kind == GAUSS_SEIDEL) {
            for (j = x->u0; j < x->u0 + x->nu; j++) {
                m->at_end[j] = (char)m->units[m->unit_of_output[m->source[j]]].stepped;
                if (m->at_end[j]) m->u_end[j] = linked(m, j, m->y_new);
            }
        }
        if ((status = step_unit(m, k, h)) != 0) return status;
        x->stepped = 1;
    }
    return accept(m, h);
}

/* --- IJCSA ------------------------------------------------------------------------------- */

static double tolerance_of(const Stepper *m, size_t input) { return m->rtol * m->scale[input] + ATOL; }

/* Largest |R_c| over its tolerance. */
static double residual(Stepper *m) {
    double worst = 0.0;
    size_t c;
    for (c = 0; c < m->nc; c++) {
        const size_t k = m->coupled[c];
        m->R[c] = linked(m, k, m->y_new) - m->U[c];
        worst = fmax(worst, fabs(m->R[c]) / tolerance_of(m, k));
    }
    return worst;
}

/* Inputs at t + h: coupled ones from U, the others from the sources already stepped. */
static void iterate_ends(Stepper *m) {
    size_t c, k;
    for (k = 0; k < m->nu; k++) m->u_end[k] = linked(m, k, m->y_new);
    for (c = 0; c < m->nc; c++) m->u_end[m->coupled[c]] = m->U[c];
}

/* One pass: every non-source unit from its saved state over [t, t + h]. */
static int pass(Stepper *m, double h, int first) {
    size_t k;
    iterate_ends(m);
    for (k = 0; k < m->n_units; k++) {
        int status;
        if (m->units[k].source) continue;
        if (!first && (status = restore(m, k)) != 0) return status;
        if ((status = step_unit(m, k, h)) != 0) return status;
    }
    m->passes++;
    return 0;
}

/* S[y][c] = dY_y/dU_c by forward differences around the current pass (its outputs in y_new). */
static int measure_sensitivities(Stepper *m, double h) {
    size_t c, j;
    int status = 0;
    memcpy(m->y_base, m->y_new, (m->ny + m->nr) * sizeof(double));
    memset(m->S, 0, m->ny * m->nu * sizeof(double));
    for (c = 0; c < m->nc && !status; c++) {
        const size_t k = m->coupled[c], owner = m->unit_of_input[k];
        const double e = 1e-6 * (fabs(m->U[c]) + m->scale[k]) + 1e-9;
        iterate_ends(m);
        m->u_end[k] += e;
        if ((status = restore(m, owner)) != 0 || (status = step_unit(m, owner, h)) != 0) break;
        for (j = m->units[owner].y0; j < m->units[owner].y0 + m->units[owner].ny; j++) {
            m->S[j * m->nu + c] = (m->y_new[j] - m->y_base[j]) / e;
        }
        memcpy(m->y_new + m->units[owner].y0, m->y_base + m->units[owner].y0,
               m->units[owner].ny * sizeof(double));
    }
    memcpy(m->y_new, m->y_base, (m->ny + m->nr) * sizeof(double));
    m->S_h = h;
    m->jacobians++;
    return status;
}

/* Solves (I - L_c S) dU = R in place (LU with partial pivoting); nonzero when singular. */
static int newton_update(Stepper *m) {
    const size_t n = m->nc;
    size_t i, j, p;
    double *A = m->A;
    for (i = 0; i < n; i++) {
        const size_t k = m->coupled[i];
        for (j = 0; j < n; j++) A[i * n + j] = (i == j) - m->sign[k] * m->S[m->source[k] * m->nu + j];
        m->dU[i] = m->R[i];
    }
    for (p = 0; p < n; p++) {
        size_t best = p;
        for (i = p + 1; i < n; i++) if (fabs(A[i * n + p]) > fabs(A[best * n + p])) best = i;
        if (A[best * n + p] == 0.0) return -1;
        if (best != p) {
            double tmp;
            for (j = 0; j < n; j++) {
                tmp = A[p * n + j]; A[p * n + j] = A[best * n + j]; A[best * n + j] = tmp;
            }
            tmp = m->dU[p]; m->dU[p] = m->dU[best]; m->dU[best] = tmp;
        }
        for (i = p + 1; i < n; i++) {
            const double l = A[i * n + p] / A[p * n + p];
            for (j = p; j < n; j++) A[i * n + j] -= l * A[p * n + j];
            m->dU[i] -= l * m->dU[p];
        }
    }
    for (i = n; i-- > 0;) {
        for (j = i + 1; j < n; j++) m->dU[i] -= A[i * n + j] * m->dU[j];
        m->dU[i] /= A[i * n + i];
    }
    for (i = 0; i < n; i++) m->U[i] += m->dU[i];
    return 0;
}

/* Restores every unit to t; returns 0 or the failure. */
static int roll_back(Stepper *m) {
    size_t k;
    int status;
    for (k = 0; k < m->n_units; k++) {
        if ((status = restore(m, k)) != 0) return status;
    }
    m->rejected++;
    return 0;
}

/* Input k at t + h extrapolated from the accepted points: held, along the secant, or along
 * the parabola through the last three. */
static double predicted(const Stepper *m, size_t k, double h) {
    const double a = m->h_prev, b = m->h_prev2;
    double d1, d2;
    if (!m->have_prev) return m->u[k];
    d1 = (m->u[k] - m->u_prev[k]) / a;
    if (m->have_prev < 2) return m->u[k] + d1 * h;
    d2 = (d1 - (m->u_prev[k] - m->u_prev2[k]) / b) / (a + b);
    return m->u[k] + h * (d1 + d2 * (h + a));
}

/* A failed FMU call or a runaway value in an attempt: the attempt fails, a smaller step may
 * mend it (an FMU whose call failed is restored from its saved state, as FMI 2.0 allows). */
static int retryable(int status) { return status == FMI_ERROR || status == DIVERGED ? 0 : status; }

/* One attempt at [t, t + h]: 1 converged, 0 not, < 0 a failure that halving cannot mend. */
static int ijcsa_attempt(Stepper *m, double h) {
    size_t c, k;
    double norm, previous = HUGE_VAL;
    int refreshed = 0, n;
    for (k = 0; k < m->n_units; k++) {
        int status;
        if (!m->units[k].source) continue;
        memcpy(m->u_end, m->u, m->nu * sizeof(double));
        if ((status = step_unit(m, k, h)) != 0) return retryable(status);
    }
    for (c = 0; c < m->nc; c++) {
        k = m->coupled[c];
        m->U[c] = predicted(m, k, h);
    }
    for (n = 0; n < MAX_PASSES; n++) {
        int status = pass(m, h, n == 0);
        if (status) return retryable(status);
        norm = residual(m);
        if (norm <= 1.0) break;
        if (!refreshed && n >= 1 && (norm > CONTRACTION * previous || m->S_h != h)) {
            if ((status = measure_sensitivities(m, h)) != 0) return retryable(status);
            refreshed = 1;
        }
        if (newton_update(m) != 0) {
            snprintf(m->message, sizeof m->message, "the interface Jacobian is singular at t = %.9g s", m->t);
            return 0;
        }
        previous = norm;
    }
    if (n == MAX_PASSES) {
        snprintf(m->message, sizeof m->message,
                 "the coupling did not converge in %d passes at t = %.9g s (residual %.3g times the tolerance)",
                 MAX_PASSES, m->t, norm);
        return 0;
    }
    return 1;
}

/* The next step: `stride` ticks, or what is left before t_final (taken whole when a step would
 * leave less than a thousandth of itself: no vanishing last step). */
static double next_step(const Stepper *m, double t_final, int *last) {
    const double h = m->stride * m->quantum;
    *last = m->t + 1.001 * h >= t_final;
    return *last ? t_final - m->t : h;
}

static int ijcsa_step(Stepper *m, double t_final) {
    size_t k;
    int status, last;
    for (k = 0; k < m->n_units; k++) {
        if ((status = save(m, k)) != 0) return status;
    }
    for (;;) {
        const double h = next_step(m, t_final, &last);
        const int outcome = ijcsa_attempt(m, h);
        if (outcome < 0) return outcome;
        if (outcome == 1) {
            if ((status = accept(m, h)) != 0) return status;
            if (last) m->t = t_final;
            /* a halved step doubles back once it is on the grid of the doubled step */
            if (++m->good_steps >= GROW_AFTER && m->stride < (1ULL << LEVELS) && m->tick % (2 * m->stride) == 0) {
                m->stride *= 2;
                m->good_steps = 0;
            }
            return 0;
        }
        if ((status = roll_back(m)) != 0) return status;
        m->good_steps = 0;
        if (m->stride == 1) {
            char reason[sizeof m->message];
            memcpy(reason, m->message, sizeof reason);
            m->failed_time = m->t;
            snprintf(m->message, sizeof m->message, "no step of %.3g s or more converges at t = %.9g s: %.400s",
                     m->quantum, m->t, reason);
            return NO_CONVERGENCE;
        }
        m->stride /= 2;
    }
}

/* --- running ------------------------------------------------------------------------------- */

static void record(const Stepper *m, size_t row, double *times, double *records) {
    const size_t width = m->nr + ENERGIES * m->n_bonds;
    times[row] = m->t;
    memcpy(records + row * width, m->y + m->ny, m->nr * sizeof(double));
    memcpy(records + row * width + m->nr, m->energy, ENERGIES * m->n_bonds * sizeof(double));
}

/* Records the state at the start (t = 0) into row 0 of the buffers. */
API void stepper_record_start(const Stepper *m, double *times, double *records) {
    record(m, 0, times, records);
}

/* Steps until t >= t_until (the last step never passes t_final, which it reaches exactly) or
 * `capacity` rows are recorded (times; records: nr values, then ENERGIES values per bond). */
API int stepper_run(Stepper *m, double t_until, double t_final, size_t capacity, double *times,
                    double *records, size_t *count) {
    *count = 0;
    if (m->failure) return m->failure;
    while (m->t < t_until && m->t < t_final) {
        int status, last;
        if (*count == capacity) return FULL;
        if (m->kind == IJCSA) {
            status = ijcsa_step(m, t_final);
        } else {
            status = explicit_step(m, next_step(m, t_final, &last));
            if (!status && last) m->t = t_final;
        }
        if (status) return m->failure = status;
        if (m->tick % m->output_stride == 0 || m->t >= t_final) record(m, (*count)++, times, records);
    }
    return DONE;
}

API const char *stepper_message(const Stepper *m) { return m->message; }

API void stepper_failure(const Stepper *m, int *unit, long *index, double *time, double *value) {
    *unit = m->failed_unit;
    *index = m->failed_index;
    *time = m->failed_time;
    *value = m->failed_value;
}

/* steps, rejected, passes, jacobians, then fmi2DoStep calls of each unit */
API void stepper_counters(const Stepper *m, unsigned long *out) {
    size_t k;
    out[0] = m->steps;
    out[1] = m->rejected;
    out[2] = m->passes;
    out[3] = m->jacobians;
    for (k = 0; k < m->n_units; k++) out[4 + k] = m->units[k].do_steps;
}

API double stepper_time(const Stepper *m) { return m->t; }

/* Profiling on (1) or off (0); returns the seconds spent in the FMUs' calls so far. */
API double stepper_profile(Stepper *m, int on) {
    m->profiling = on;
    return m->fmu_seconds;
}
API double stepper_step(const Stepper *m) { return m->stride * m->quantum; }
