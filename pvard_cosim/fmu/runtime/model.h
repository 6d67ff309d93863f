/* The contract between the hand-written FMI 2.0 runtime (fmi2.c, rosenbrock.c) and the
 * generated model.c of one FMU. Everything FMI-generic lives in the runtime; model.c knows
 * only its own equations.
 *
 * The generated "config.h" (included below) defines, for its model:
 *   MODEL_IDENTIFIER      the FMU's model identifier (C identifier, no quotes)
 *   INSTANTIATION_TOKEN   the GUID string, e.g. "{6b1f...}"
 *   N_REALS, N_INTEGERS   number of Real / Integer variables; value references are 0..N-1
 *                         for each type, in the order of REAL_VARIABLES / INTEGER_VARIABLES
 *   N_STATES              continuous states
 *   N_INPUTS, N_OUTPUTS   Real inputs / outputs
 *   N_EVENT_INDICATORS    zero-crossing functions (kinks of Piecewise laws)
 *   N_TRACKED             Real outputs whose extremes over a step the runtime keeps
 *   VR_RTOL, VR_ATOL      value references of the Real parameters that set the Co-Simulation
 *                         integrator's relative and absolute tolerance
 * All counts may be 0; arrays are declared with at least one element.
 */
#ifndef PVARD_MODEL_H
#define PVARD_MODEL_H

#include <stddef.h>
#include "config.h"

#define AT_LEAST_ONE(n) ((n) > 0 ? (n) : 1)

typedef enum {
    CAUSALITY_PARAMETER,            /* fixed parameter: settable before initialisation */
    CAUSALITY_CALCULATED_PARAMETER, /* computed in model_initialize, read-only */
    CAUSALITY_INPUT,
    CAUSALITY_OUTPUT,
    CAUSALITY_LOCAL,                /* states, derivatives, algebraic variables */
    CAUSALITY_INDEPENDENT           /* time (not in the variable arrays) */
} Causality;

typedef struct {
    const char *name;      /* as in modelDescription.xml, for log messages */
    Causality causality;
    double min, max;       /* allowed range of parameters and inputs (inclusive); +-HUGE_VAL if open */
} VariableInfo;

typedef struct {
    double time;
    double r[AT_LEAST_ONE(N_REALS)];    /* indexed by Real value reference */
    int i[AT_LEAST_ONE(N_INTEGERS)];    /* indexed by Integer value reference */
} ModelData;

extern const VariableInfo REAL_VARIABLES[AT_LEAST_ONE(N_REALS)];
extern const VariableInfo INTEGER_VARIABLES[AT_LEAST_ONE(N_INTEGERS)];
extern const unsigned STATE_VR[AT_LEAST_ONE(N_STATES)];      /* Real vr of each state x_k */
extern const unsigned DERIVATIVE_VR[AT_LEAST_ONE(N_STATES)]; /* Real vr of der(x_k) */
extern const unsigned INPUT_VR[AT_LEAST_ONE(N_INPUTS)];      /* Real vr of each input u_k */
extern const unsigned OUTPUT_VR[AT_LEAST_ONE(N_OUTPUTS)];    /* Real vr of each output y_k */
/* The Real outputs whose extremes over a Co-Simulation step the runtime keeps (at every accepted
 * integrator step), and the Real vrs of their least and greatest values (locals). */
extern const unsigned TRACKED_VR[AT_LEAST_ONE(N_TRACKED)];
extern const unsigned LOW_VR[AT_LEAST_ONE(N_TRACKED)];
extern const unsigned HIGH_VR[AT_LEAST_ONE(N_TRACKED)];
/* Typical magnitude of each state: the absolute tolerance of an integrator is atol*nominal
 * (fmi2GetNominalsOfContinuousStates; fmpy's CVODE uses rtol*nominal). */
extern const double STATE_NOMINAL[AT_LEAST_ONE(N_STATES)];

/* Start values of every variable (parameters at their defaults; states at a guess). */
void model_start_values(ModelData *m);

/* Checks across parameters that a min/max range cannot express (e.g. inner < outer radius).
 * The runtime has already checked every parameter against its min/max. Returns 0 when valid,
 * otherwise writes a message naming the variable, its value and the allowed range into msg. */
int model_check_parameters(const ModelData *m, char *msg, size_t size);

/* Computes calculated parameters and the initial states (static equilibrium) from the
 * parameters, inputs and time. Returns 0 on success, otherwise writes a message. */
int model_initialize(ModelData *m, char *msg, size_t size);

/* From time, states, inputs and parameters computes every algebraic variable, the state
 * derivatives (into r[DERIVATIVE_VR[k]]) and the outputs. */
void model_evaluate(ModelData *m);

/* Dense partial derivatives at the current point (model_evaluate need not be called first):
 *   dfdx[N_STATES*N_STATES], dfdu[N_STATES*N_INPUTS], dydx[N_OUTPUTS*N_STATES],
 *   dydu[N_OUTPUTS*N_INPUTS], row-major (row = derivative/output, column = state/input);
 *   dfdt[N_STATES], dydt[N_OUTPUTS]: partial derivative with respect to explicit time.
 * Any pointer may be NULL, then that block is skipped. */
void model_jacobian(const ModelData *m, double *dfdx, double *dfdu, double *dydx,
                    double *dydu, double *dfdt, double *dydt);

/* Zero-crossing functions z[N_EVENT_INDICATORS]; a sign change marks a kink of the model. */
void model_event_indicators(const ModelData *m, double *z);

/* For implicit calculated parameters: a root of f(m, x) near guess (bracketed by expanding
 * around it, then safeguarded Newton). f returns the residual and writes its slope to *slope.
 * Returns 0 and the root in *root, or nonzero when no sign change was found or f is not finite. */
typedef double (*ScalarResidual)(const ModelData *m, double x, double *slope);
int solve_scalar(ScalarResidual f, const ModelData *m, double guess, double *root);

#endif
