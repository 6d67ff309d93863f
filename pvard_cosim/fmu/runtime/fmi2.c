/* FMI 2.0 Model Exchange and Co-Simulation for every generated model: the state machine,
 * variable access, FMU states, derivatives and fmi2DoStep with the RODAS4 integrator. The
 * model itself is reached only through model.h.
 *
 * One FMU binary from a generated config.h + model.c in MODEL_DIR (zig cc builds the same
 * sources for Windows and macOS):
 *   gcc -std=c99 -Wall -Wextra -Werror -pedantic -O2 -fPIC -shared -fvisibility=hidden
 *       -I<this folder> -IMODEL_DIR MODEL_DIR/model.c fmi2.c rosenbrock.c
 *       -o binaries/linux64/<MODEL_IDENTIFIER>.so -lm */
#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"
#include "rosenbrock.h"

/* Counts as variables: a loop bound like `k < N_INPUTS` with a zero count would trip
 * -Wtype-limits. */
static const size_t NR = N_REALS, NI = N_INTEGERS, NX = N_STATES, NU = N_INPUTS,
                    NY = N_OUTPUTS, NZ = N_EVENT_INDICATORS, NT = N_TRACKED;

/* fmi2DoStep fails when the importer's time differs from the instance time by more. */
#define TIME_TOLERANCE(t) (1e-9 * fmax(1.0, fabs(t)))
/* Attempted integrator steps per communication step before fmi2DoStep gives up. */
#define MAX_STEPS 100000UL
#define MESSAGE_SIZE 1024

/* ---------------------------------------------------------------------------------------
 * Instance
 * ------------------------------------------------------------------------------------- */

typedef enum {
    INSTANTIATED = 1 << 0,
    INITIALIZATION_MODE = 1 << 1,
    EVENT_MODE = 1 << 2,
    CONTINUOUS_TIME_MODE = 1 << 3,
    STEP_COMPLETE = 1 << 4,
    TERMINATED = 1 << 5,
    ERROR_STATE = 1 << 6
} State;

/* Added to a state mask: the function belongs to one interface type only. */
#define ME_ONLY (1 << 8)
#define CS_ONLY (1 << 9)

#define ANY_STATE (INSTANTIATED | INITIALIZATION_MODE | EVENT_MODE | CONTINUOUS_TIME_MODE | \
                   STEP_COMPLETE | TERMINATED | ERROR_STATE)
#define MASK_GET (INITIALIZATION_MODE | EVENT_MODE | CONTINUOUS_TIME_MODE | STEP_COMPLETE | \
                  TERMINATED | ERROR_STATE)
#define MASK_SET_REAL (INSTANTIATED | INITIALIZATION_MODE | EVENT_MODE | \
                       CONTINUOUS_TIME_MODE | STEP_COMPLETE)
#define MASK_SET_INTEGER (INSTANTIATED | INITIALIZATION_MODE | EVENT_MODE | STEP_COMPLETE)
#define MASK_ME_GET (ME_ONLY | INITIALIZATION_MODE | EVENT_MODE | CONTINUOUS_TIME_MODE | \
                     TERMINATED | ERROR_STATE)
/* Not in the error state (FMI 2.0, section 4.2.4): the failure's time is in its message. */
#define MASK_CS_STATUS (CS_ONLY | STEP_COMPLETE | TERMINATED)

/* The LogCategories of every modelDescription.xml. Errors are always logged; "logAll"
 * enables every category and traces each FMI call. */
typedef enum { LOG_EVENTS, LOG_STATUS_ERROR, LOG_STATISTICS, LOG_ALL, N_CATEGORIES } Category;

static const char *const CATEGORY_NAMES[N_CATEGORIES] = {
    "logEvents", "logStatusError", "logStatistics", "logAll"};

/* Everything an FMU state captures; plain data, copied bytewise. */
typedef struct {
    ModelData m;
    State state;
    double udot[AT_LEAST_ONE(N_INPUTS)]; /* Co-Simulation input derivatives */
    double h;                            /* integrator step-size memory */
    double last_successful_time;
    bool stop_time_defined;
    double stop_time;
} Snapshot;

typedef struct {
    uint32_t magic;
    uint32_t type;
    uint64_t size;
    uint64_t token_hash;
    uint64_t checksum; /* of the snapshot's bytes */
} Header;

typedef struct {
    Header header;
    Snapshot snapshot;
} StoredState;

#define STATE_MAGIC 0x50564644u /* "PVFD" */

typedef struct {
    fmi2CallbackFunctions cb;
    char *name;
    fmi2Type type;
    bool logging_on; /* as given to fmi2Instantiate, restored by fmi2Reset */
    bool log[N_CATEGORIES];
    bool dirty;      /* model_evaluate is due before values are read */
    ModelData defaults; /* the start values: the generator's, then resources/start_values */
    Snapshot s;
    Rodas4Stats stats;
    /* inputs at the start of the communication step, extrapolated with s.udot */
    double t_step;
    double u_step[AT_LEAST_ONE(N_INPUTS)];
    double x[AT_LEAST_ONE(N_STATES)];
    double dfdx[AT_LEAST_ONE(N_STATES * N_STATES)];
    double dfdu[AT_LEAST_ONE(N_STATES * N_INPUTS)];
    double dydx[AT_LEAST_ONE(N_OUTPUTS * N_STATES)];
    double dydu[AT_LEAST_ONE(N_OUTPUTS * N_INPUTS)];
    double dfdt[AT_LEAST_ONE(N_STATES)];
    double dydt[AT_LEAST_ONE(N_OUTPUTS)];
    double work[RODAS4_WORK_SIZE(N_STATES, N_EVENT_INDICATORS)];
    size_t pivot[AT_LEAST_ONE(N_STATES)];
} Instance;

static const char *state_name(State state) {
    switch (state) {
    case INSTANTIATED: return "instantiated";
    case INITIALIZATION_MODE: return "initializationMode";
    case EVENT_MODE: return "eventMode";
    case CONTINUOUS_TIME_MODE: return "continuousTimeMode";
    case STEP_COMPLETE: return "stepComplete";
    case TERMINATED: return "terminated";
    default: return "error";
    }
}

static const char *causality_name(Causality causality) {
    switch (causality) {
    case CAUSALITY_PARAMETER: return "a parameter";
    case CAUSALITY_CALCULATED_PARAMETER: return "a calculated parameter";
    case CAUSALITY_INPUT: return "an input";
    case CAUSALITY_OUTPUT: return "an output";
    case CAUSALITY_LOCAL: return "a local variable";
    default: return "the independent variable";
    }
}

/* ---------------------------------------------------------------------------------------
 * Logging
 * ------------------------------------------------------------------------------------- */

/* The logger treats the message as a printf format: a literal '%' must be doubled. */
static void escape_percent(const char *text, char *out, size_t size) {
    size_t j = 0;
    for (; *text && j + 2 < size; text++) {
        if (*text == '%') out[j++] = '%';
        out[j++] = *text;
    }
    out[j] = '\0';
}

static void emit(const fmi2CallbackFunctions *cb, const char *name, fmi2Status status,
                 Category category, const char *format, va_list args) {
    char text[MESSAGE_SIZE], escaped[2 * MESSAGE_SIZE];
    vsnprintf(text, sizeof text, format, args);
    escape_percent(text, escaped, sizeof escaped);
    cb->logger(cb->componentEnvironment, name, status, CATEGORY_NAMES[category], escaped);
}

/* Error messages always reach the logger; the instance can only be restored or reset. */
static fmi2Status fail(Instance *s, const char *format, ...) {
    va_list args;
    va_start(args, format);
    emit(&s->cb, s->name, fmi2Error, LOG_STATUS_ERROR, format, args);
    va_end(args);
    s->s.state = ERROR_STATE;
    return fmi2Error;
}

static void log_debug(const Instance *s, fmi2Status status, Category category,
                      const char *format, ...) {
    va_list args;
    if (!s->log[category] && !s->log[LOG_ALL]) return;
    va_start(args, format);
    emit(&s->cb, s->name, status, category, format, args);
    va_end(args);
}

static void log_without_instance(const fmi2CallbackFunctions *cb, const char *name,
                                 const char *format, ...) {
    va_list args;
    va_start(args, format);
    emit(cb, name, fmi2Error, LOG_STATUS_ERROR, format, args);
    va_end(args);
}

/* The instance, if function f may be called in its state; otherwise NULL (logged). */
static Instance *enter(fmi2Component c, const char *f, unsigned mask) {
    Instance *s = (Instance *)c;
    if (!s) return NULL;
    if ((mask & ME_ONLY) && s->type != fmi2ModelExchange) {
        fail(s, "%s: only a Model Exchange instance provides this function", f);
        return NULL;
    }
    if ((mask & CS_ONLY) && s->type != fmi2CoSimulation) {
        fail(s, "%s: only a Co-Simulation instance provides this function", f);
        return NULL;
    }
    if (!(mask & (unsigned)s->s.state)) {
        fail(s, "%s must not be called in state %s", f, state_name(s->s.state));
        return NULL;
    }
    log_debug(s, fmi2OK, LOG_ALL, "%s", f);
    return s;
}

/* ---------------------------------------------------------------------------------------
 * Model evaluation
 * ------------------------------------------------------------------------------------- */

static size_t index_of(fmi2ValueReference vr, const unsigned *list, size_t n) {
    size_t k = 0;
    while (k < n && list[k] != vr) k++;
    return k;
}

static const char *real_name(fmi2ValueReference vr) {
    return vr < NR ? REAL_VARIABLES[vr].name : "?";
}

/* Parameters and inputs: finite and in [min, max]. Otherwise false and the reason in msg. */
static bool in_range(const VariableInfo *v, double value, char *msg, size_t size) {
    if (!isfinite(value)) {
        snprintf(msg, size, "variable \"%s\" = %g is not finite", v->name, value);
        return false;
    }
    if (value >= v->min && value <= v->max) return true;
    snprintf(msg, size, "variable \"%s\" = %g is outside the allowed range [%g, %g]", v->name,
             value, v->min, v->max);
    return false;
}

static fmi2Status check_range(Instance *s, const char *f, const VariableInfo *v, double value) {
    char msg[MESSAGE_SIZE];
    return in_range(v, value, msg, sizeof msg) ? fmi2OK : fail(s, "%s: %s", f, msg);
}

/* Every Real value, the computed ones included: after initialization. */
static fmi2Status check_all_finite(Instance *s, const char *f) {
    size_t k;
    for (k = 0; k < NR; k++) {
        if (!isfinite(s->s.m.r[k])) {
            return fail(s, "%s: variable \"%s\" = %g is not finite", f, REAL_VARIABLES[k].name,
                        s->s.m.r[k]);
        }
    }
    return fmi2OK;
}

/* Start values come from the generator, not through fmi2SetReal: check them here too. */
static fmi2Status check_ranges(Instance *s, const char *f) {
    size_t k;
    for (k = 0; k < NR; k++) {
        const Causality c = REAL_VARIABLES[k].causality;
        if ((c == CAUSALITY_PARAMETER || c == CAUSALITY_INPUT) &&
            check_range(s, f, &REAL_VARIABLES[k], s->s.m.r[k]) != fmi2OK) {
            return fmi2Error;
        }
    }
    for (k = 0; k < NI; k++) {
        const Causality c = INTEGER_VARIABLES[k].causality;
        if ((c == CAUSALITY_PARAMETER || c == CAUSALITY_INPUT) &&
            check_range(s, f, &INTEGER_VARIABLES[k], s->s.m.i[k]) != fmi2OK) {
            return fmi2Error;
        }
    }
    return fmi2OK;
}

static fmi2Status initialize(Instance *s, const char *f) {
    char msg[MESSAGE_SIZE] = "";
    if (check_ranges(s, f) != fmi2OK) return fmi2Error;
    if (model_check_parameters(&s->s.m, msg, sizeof msg) != 0) return fail(s, "%s: %s", f, msg);
    if (model_initialize(&s->s.m, msg, sizeof msg) != 0) return fail(s, "%s: %s", f, msg);
    return fmi2OK;
}

/* Lazy evaluation; in initialization mode the initial values follow the parameters. */
static fmi2Status update(Instance *s, const char *f) {
    if (!s->dirty) return fmi2OK;
    if (s->s.state == INITIALIZATION_MODE && initialize(s, f) != fmi2OK) return fmi2Error;
    model_evaluate(&s->s.m);
    s->dirty = false;
    return fmi2OK;
}

/* The tracked outputs' extremes over a Co-Simulation step: from their values at its start, then
 * at the end of every accepted integrator step (just past each located kink, where a force
 * jumps), so that a spike between two communication points is kept. */
static void track_from_here(Instance *s) {
    size_t k;
    for (k = 0; k < NT; k++) s->s.m.r[LOW_VR[k]] = s->s.m.r[HIGH_VR[k]] = s->s.m.r[TRACKED_VR[k]];
}

static void start(Instance *s) {
    Category k;
    memset(&s->s, 0, sizeof s->s);
    memset(&s->stats, 0, sizeof s->stats);
    s->s.m = s->defaults;
    s->s.state = INSTANTIATED;
    s->dirty = true;
    for (k = LOG_EVENTS; k < N_CATEGORIES; k++) s->log[k] = s->logging_on;
}

/* ---------------------------------------------------------------------------------------
 * Common functions
 * ------------------------------------------------------------------------------------- */

FMI2_Export const char *fmi2GetTypesPlatform(void) {
    return fmi2TypesPlatform;
}

FMI2_Export const char *fmi2GetVersion(void) {
    return fmi2Version;
}

static bool find_category(const char *name, Category *category) {
    for (*category = LOG_EVENTS; *category < N_CATEGORIES; (*category)++) {
        if (name && strcmp(name, CATEGORY_NAMES[*category]) == 0) return true;
    }
    return false;
}

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn,
                                           size_t nCategories, const fmi2String categories[]) {
    Instance *s = enter(c, "fmi2SetDebugLogging", ANY_STATE);
    Category k;
    size_t i;
    if (!s) return fmi2Error;
    if (nCategories > 0 && !categories) return fail(s, "fmi2SetDebugLogging: categories is NULL");
    for (i = 0; i < nCategories; i++) {
        if (!find_category(categories[i], &k)) {
            return fail(s, "fmi2SetDebugLogging: unknown log category \"%s\"",
                        categories[i] ? categories[i] : "(null)");
        }
    }
    if (nCategories == 0) {
        for (k = LOG_EVENTS; k < N_CATEGORIES; k++) s->log[k] = loggingOn != fmi2False;
    }
    for (i = 0; i < nCategories; i++) {
        find_category(categories[i], &k);
        s->log[k] = loggingOn != fmi2False;
    }
    return fmi2OK;
}

static char *copy_string(const fmi2CallbackFunctions *cb, const char *text) {
    char *copy = (char *)cb->allocateMemory(strlen(text) + 1, 1);
    if (copy) strcpy(copy, text);
    return copy;
}

/* ---------------------------------------------------------------------------------------
 * Start values from the FMU's resources. A copy of an FMU may carry resources/start_values,
 * "<parameter name> <value>" a line (the SSP export writes one per component, and the same
 * values as start attributes in its modelDescription.xml), so that an importer that applies no
 * parameter set runs it at those values. The values are range-checked at initialisation, as
 * every start value is.
 * ------------------------------------------------------------------------------------- */

#define START_VALUES "start_values"

static int hex_digit(int c) { return isdigit(c) ? c - '0' : tolower(c) - 'a' + 10; }

/* The local folder a file: URI names ("file:///a/b%20c", "file:/a", "file://localhost/a"),
 * percent-decoded into path[size]; 0 for no URI, another host or a path too long. */
static int uri_path(const char *uri, char *path, size_t size) {
    const char *p;
    size_t n = 0;
    if (!uri || strncmp(uri, "file:", 5) != 0) return 0;
    p = uri + 5;
    if (strncmp(p, "//localhost/", 12) == 0) p += 11;
    else if (strncmp(p, "///", 3) == 0) p += 2;
    else if (strncmp(p, "//", 2) == 0) return 0;
#ifdef _WIN32
    if (p[0] == '/' && isalpha((unsigned char)p[1]) && p[2] == ':') p++; /* /C:/... */
#endif
    for (; *p; p++) {
        int c = (unsigned char)*p;
        if (c == '%' && isxdigit((unsigned char)p[1]) && isxdigit((unsigned char)p[2])) {
            c = 16 * hex_digit((unsigned char)p[1]) + hex_digit((unsigned char)p[2]);
            p += 2;
        }
        if (n + 1 >= size) return 0;
        path[n++] = (char)c;
    }
    while (n > 1 && path[n - 1] == '/') n--;
    path[n] = '\0';
    return 1;
}

static long parameter_index(const VariableInfo *variables, size_t n, const char *name) {
    size_t k;
    for (k = 0; k < n; k++) {
        if (variables[k].causality == CAUSALITY_PARAMETER && strcmp(variables[k].name, name) == 0) return (long)k;
    }
    return -1;
}

/* resources/start_values into m (nothing there: nothing to do); -1 with msg naming the line. */
static int read_start_values(const char *resources, ModelData *m, char *msg, size_t size) {
    char path[4096], line[512], name[256], extra;
    unsigned long number = 0;
    FILE *file;
    int failed = 0;
    if (!uri_path(resources, path, sizeof path - sizeof START_VALUES - 1)) return 0;
    strcat(path, "/" START_VALUES);
    if (!(file = fopen(path, "r"))) return 0;
    while (!failed && fgets(line, sizeof line, file)) {
        double value;
        long k = -1;
        number++;
        failed = 1;
        if (!strchr(line, '\n') && !feof(file)) {
            snprintf(msg, size, "%s, line %lu: longer than %u characters", path, number, (unsigned)sizeof line - 2);
        } else if (line[strspn(line, " \t\r\n")] == '\0' || line[0] == '#') {
            failed = 0;
        } else if (sscanf(line, "%255s %lf %c", name, &value, &extra) != 2) {
            snprintf(msg, size, "%s, line %lu: not \"<parameter> <number>\"", path, number);
        } else if ((k = parameter_index(REAL_VARIABLES, NR, name)) >= 0) {
            m->r[k] = value;
            failed = 0;
        } else if ((k = parameter_index(INTEGER_VARIABLES, NI, name)) < 0) {
            snprintf(msg, size, "%s, line %lu: %s is not a parameter of this FMU", path, number, name);
        } else if (value != floor(value) || fabs(value) > 2147483647.0) {
            snprintf(msg, size, "%s, line %lu: %s is an Integer; %g is not one", path, number, name, value);
        } else {
            m->i[k] = (int)value;
            failed = 0;
        }
    }
    fclose(file);
    return failed ? -1 : 0;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *s;
    const char *name = instanceName ? instanceName : "";
    char msg[MESSAGE_SIZE];
    (void)visible;

    if (!functions || !functions->logger) return NULL;
    if (!functions->allocateMemory || !functions->freeMemory) {
        log_without_instance(functions, name, "fmi2Instantiate: allocateMemory and freeMemory are required");
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        log_without_instance(functions, name, "fmi2Instantiate: unknown fmuType %d", (int)fmuType);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, INSTANTIATION_TOKEN) != 0) {
        log_without_instance(functions, name, "fmi2Instantiate: fmuGUID \"%s\" is not %s",
                             fmuGUID ? fmuGUID : "(null)", INSTANTIATION_TOKEN);
        return NULL;
    }
    s = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    if (!s || !(s->name = copy_string(functions, name))) {
        if (s) functions->freeMemory(s);
        log_without_instance(functions, name, "fmi2Instantiate: out of memory");
        return NULL;
    }
    s->cb = *functions;
    s->type = fmuType;
    s->logging_on = loggingOn != fmi2False;
    model_start_values(&s->defaults);
    if (read_start_values(fmuResourceLocation, &s->defaults, msg, sizeof msg) != 0) {
        log_without_instance(functions, name, "fmi2Instantiate: %s", msg);
        functions->freeMemory(s->name);
        functions->freeMemory(s);
        return NULL;
    }
    start(s);
    log_debug(s, fmi2OK, LOG_ALL, "fmi2Instantiate");
    return s;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) {
    Instance *s = (Instance *)c;
    if (!s) return;
    log_debug(s, fmi2OK, LOG_ALL, "fmi2FreeInstance");
    s->cb.freeMemory(s->name);
    s->cb.freeMemory(s);
}

/* The tolerance is checked but not used: the Co-Simulation integrator takes its tolerances
 * from the parameters VR_RTOL and VR_ATOL, a Model Exchange importer integrates itself. */
FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                           fmi2Real tolerance, fmi2Real startTime,
                                           fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    const char *f = "fmi2SetupExperiment";
    Instance *s = enter(c, f, INSTANTIATED);
    if (!s) return fmi2Error;
    if (!isfinite(startTime)) return fail(s, "%s: startTime = %g is not finite", f, startTime);
    if (toleranceDefined && !(tolerance > 0.0 && isfinite(tolerance))) {
        return fail(s, "%s: tolerance = %g must be positive and finite", f, tolerance);
    }
    if (stopTimeDefined && !isfinite(stopTime)) {
        return fail(s, "%s: stopTime = %g is not finite", f, stopTime);
    }
    if (stopTimeDefined && !(stopTime >= startTime)) {
        return fail(s, "%s: stopTime = %g is before startTime = %g", f, stopTime, startTime);
    }
    s->s.m.time = startTime;
    s->s.last_successful_time = startTime;
    s->s.stop_time_defined = stopTimeDefined != fmi2False;
    s->s.stop_time = stopTime;
    s->dirty = true;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *s = enter(c, "fmi2EnterInitializationMode", INSTANTIATED);
    if (!s) return fmi2Error;
    s->s.state = INITIALIZATION_MODE;
    s->dirty = true;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *s = enter(c, "fmi2ExitInitializationMode", INITIALIZATION_MODE);
    if (!s) return fmi2Error;
    s->dirty = true;
    if (update(s, "fmi2ExitInitializationMode") != fmi2OK) return fmi2Error;
    track_from_here(s);
    if (check_all_finite(s, "fmi2ExitInitializationMode") != fmi2OK) return fmi2Error;
    s->s.state = s->type == fmi2ModelExchange ? EVENT_MODE : STEP_COMPLETE;
    s->s.last_successful_time = s->s.m.time;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *s = enter(c, "fmi2Terminate", EVENT_MODE | CONTINUOUS_TIME_MODE | STEP_COMPLETE);
    if (!s) return fmi2Error;
    if (s->type == fmi2CoSimulation) {
        log_debug(s, fmi2OK, LOG_STATISTICS,
                  "fmi2Terminate: %lu accepted steps, %lu rejected steps, "
                  "%lu function evaluations, %lu located events",
                  s->stats.accepted, s->stats.rejected, s->stats.evaluations, s->stats.events);
    }
    s->s.state = TERMINATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    Instance *s = enter(c, "fmi2Reset", ANY_STATE);
    if (!s) return fmi2Error;
    start(s);
    return fmi2OK;
}

/* ---------------------------------------------------------------------------------------
 * Getting and setting variable values
 * ------------------------------------------------------------------------------------- */

static fmi2Status check_vr(Instance *s, const char *f, fmi2ValueReference vr, size_t n) {
    if (vr < n) return fmi2OK;
    return fail(s, "%s: unknown value reference %u", f, (unsigned)vr);
}

/* Parameters only until initialization ends, inputs whenever fmi2Set* is allowed. */
static fmi2Status check_settable(Instance *s, const char *f, const VariableInfo *v,
                                 double value) {
    if (v->causality == CAUSALITY_PARAMETER) {
        if (!(s->s.state & (INSTANTIATED | INITIALIZATION_MODE))) {
            return fail(s, "%s: parameter \"%s\" cannot be set in state %s", f, v->name,
                        state_name(s->s.state));
        }
    } else if (v->causality != CAUSALITY_INPUT) {
        return fail(s, "%s: variable \"%s\" is %s and cannot be set", f, v->name,
                    causality_name(v->causality));
    }
    return check_range(s, f, v, value);
}

static void reset_input_derivative(Instance *s, fmi2ValueReference vr) {
    const size_t k = index_of(vr, INPUT_VR, NU);
    if (k < NU) s->s.udot[k] = 0.0;
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   fmi2Real value[]) {
    const char *f = "fmi2GetReal";
    Instance *s = enter(c, f, MASK_GET);
    size_t i;
    if (!s || update(s, f) != fmi2OK) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (check_vr(s, f, vr[i], NR) != fmi2OK) return fmi2Error;
        value[i] = s->s.m.r[vr[i]];
    }
    for (i = 0; i < nvr; i++) {
        if (!isfinite(value[i])) {
            return fail(s, "%s: variable \"%s\" is not finite (%g)", f, real_name(vr[i]),
                        value[i]);
        }
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, fmi2Integer value[]) {
    const char *f = "fmi2GetInteger";
    Instance *s = enter(c, f, MASK_GET);
    size_t i;
    if (!s || update(s, f) != fmi2OK) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (check_vr(s, f, vr[i], NI) != fmi2OK) return fmi2Error;
        value[i] = s->s.m.i[vr[i]];
    }
    return fmi2OK;
}

/* All values are checked before any is set: a refused call changes nothing. */
FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[]) {
    const char *f = "fmi2SetReal";
    Instance *s = enter(c, f, MASK_SET_REAL);
    size_t i;
    if (!s) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (check_vr(s, f, vr[i], NR) != fmi2OK ||
            check_settable(s, f, &REAL_VARIABLES[vr[i]], value[i]) != fmi2OK) {
            return fmi2Error;
        }
    }
    for (i = 0; i < nvr; i++) {
        s->s.m.r[vr[i]] = value[i];
        reset_input_derivative(s, vr[i]);
    }
    s->dirty = true;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, const fmi2Integer value[]) {
    const char *f = "fmi2SetInteger";
    Instance *s = enter(c, f, MASK_SET_INTEGER);
    size_t i;
    if (!s) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (check_vr(s, f, vr[i], NI) != fmi2OK ||
            check_settable(s, f, &INTEGER_VARIABLES[vr[i]], value[i]) != fmi2OK) {
            return fmi2Error;
        }
    }
    for (i = 0; i < nvr; i++) s->s.m.i[vr[i]] = value[i];
    s->dirty = true;
    return fmi2OK;
}

/* The models have no Boolean and no String variables. */
static fmi2Status no_variables(fmi2Component c, const char *f, unsigned mask, size_t nvr,
                               const char *type) {
    Instance *s = enter(c, f, mask);
    if (!s) return fmi2Error;
    return nvr == 0 ? fmi2OK : fail(s, "%s: the model has no %s variables", f, type);
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return no_variables(c, "fmi2GetBoolean", MASK_GET, nvr, "Boolean");
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[],
                                     size_t nvr, fmi2String value[]) {
    (void)vr;
    (void)value;
    return no_variables(c, "fmi2GetString", MASK_GET, nvr, "String");
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, const fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return no_variables(c, "fmi2SetBoolean", MASK_SET_INTEGER, nvr, "Boolean");
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[],
                                     size_t nvr, const fmi2String value[]) {
    (void)vr;
    (void)value;
    return no_variables(c, "fmi2SetString", MASK_SET_INTEGER, nvr, "String");
}

/* ---------------------------------------------------------------------------------------
 * FMU states
 * ------------------------------------------------------------------------------------- */

/* FNV-1a 64: the token hash refuses a state of another model, the checksum a corrupted one. */
static uint64_t fnv1a(const void *data, size_t size) {
    const unsigned char *p = (const unsigned char *)data;
    uint64_t hash = UINT64_C(14695981039346656037);
    for (; size > 0; size--, p++) hash = (hash ^ *p) * UINT64_C(1099511628211);
    return hash;
}

static uint64_t token_hash(void) {
    return fnv1a(INSTANTIATION_TOKEN, strlen(INSTANTIATION_TOKEN));
}

static Header make_header(const Instance *s, const Snapshot *snapshot) {
    Header h;
    memset(&h, 0, sizeof h);
    h.magic = STATE_MAGIC;
    h.type = (uint32_t)s->type;
    h.size = sizeof(StoredState);
    h.token_hash = token_hash();
    h.checksum = fnv1a(snapshot, sizeof *snapshot);
    return h;
}

static fmi2Status check_header(Instance *s, const char *f, const StoredState *stored) {
    const Header *h = &stored->header;
    if (h->magic != STATE_MAGIC || h->size != sizeof(StoredState)) {
        return fail(s, "%s: the data is not an FMU state of this runtime", f);
    }
    if (h->token_hash != token_hash()) {
        return fail(s, "%s: the FMU state belongs to another model (instantiation token)", f);
    }
    if (h->type != (uint32_t)s->type) {
        return fail(s, "%s: the FMU state belongs to a %s instance", f,
                    h->type == fmi2ModelExchange ? "Model Exchange" : "Co-Simulation");
    }
    if (h->checksum != fnv1a(&stored->snapshot, sizeof stored->snapshot)) {
        return fail(s, "%s: the FMU state is corrupted (checksum mismatch)", f);
    }
    return fmi2OK;
}

/* What the instance can be in: a state of its interface type, finite values, parameters in
 * their ranges (and consistent, once initialized). Algebraic variables, derivatives and
 * outputs are recomputed from the rest, not checked. */
static bool valid_snapshot(const Instance *s, const Snapshot *p, char *msg, size_t size) {
    const unsigned states = INSTANTIATED | INITIALIZATION_MODE | TERMINATED | ERROR_STATE |
                            (s->type == fmi2ModelExchange ? EVENT_MODE | CONTINUOUS_TIME_MODE
                                                          : STEP_COMPLETE);
    const unsigned state = (unsigned)p->state;
    unsigned char stop_time_defined;
    size_t k;
    memcpy(&stop_time_defined, &p->stop_time_defined, 1); /* any byte, read without UB */
    if (!(state & states) || (state & (state - 1))) {
        snprintf(msg, size, "unknown instance state %u", state);
        return false;
    }
    if (!isfinite(p->m.time) || !isfinite(p->last_successful_time) || stop_time_defined > 1 ||
        (stop_time_defined && !isfinite(p->stop_time))) {
        snprintf(msg, size, "the time, last successful time or stop time is not finite");
        return false;
    }
    if (!(p->h >= 0.0 && isfinite(p->h))) {
        snprintf(msg, size, "the integrator step size %g is not finite and non-negative", p->h);
        return false;
    }
    for (k = 0; k < NR; k++) {
        const VariableInfo *v = &REAL_VARIABLES[k];
        if (v->causality == CAUSALITY_PARAMETER && !in_range(v, p->m.r[k], msg, size)) return false;
    }
    for (k = 0; k < NI; k++) {
        const VariableInfo *v = &INTEGER_VARIABLES[k];
        if (v->causality == CAUSALITY_PARAMETER && !in_range(v, p->m.i[k], msg, size)) return false;
    }
    if ((state & (EVENT_MODE | CONTINUOUS_TIME_MODE | STEP_COMPLETE | TERMINATED)) &&
        model_check_parameters(&p->m, msg, size) != 0) {
        return false; /* initialized with parameters it would have refused */
    }
    for (k = 0; k < NR; k++) {
        const Causality c = REAL_VARIABLES[k].causality;
        const bool independent = c == CAUSALITY_CALCULATED_PARAMETER || c == CAUSALITY_INPUT ||
                                 index_of((fmi2ValueReference)k, STATE_VR, NX) < NX;
        if (independent && !isfinite(p->m.r[k])) {
            snprintf(msg, size, "variable \"%s\" = %g is not finite", REAL_VARIABLES[k].name,
                     p->m.r[k]);
            return false;
        }
    }
    for (k = 0; k < NU; k++) {
        if (!isfinite(p->udot[k])) {
            snprintf(msg, size, "the derivative of \"%s\" is not finite", real_name(INPUT_VR[k]));
            return false;
        }
    }
    return true;
}

static fmi2Status check_snapshot(Instance *s, const char *f, const Snapshot *p) {
    char msg[MESSAGE_SIZE];
    return valid_snapshot(s, p, msg, sizeof msg) ? fmi2OK
                                                 : fail(s, "%s: invalid FMU state: %s", f, msg);
}

/* Reuses *state when the importer passes one back, as the standard allows. */
static StoredState *state_storage(Instance *s, fmi2FMUstate *state) {
    if (!*state) *state = s->cb.allocateMemory(1, sizeof(StoredState));
    return (StoredState *)*state;
}

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    const char *f = "fmi2GetFMUstate";
    Instance *s = enter(c, f, ANY_STATE);
    StoredState *stored;
    if (!s) return fmi2Error;
    if (!FMUstate) return fail(s, "%s: FMUstate must not be NULL", f);
    if (check_snapshot(s, f, &s->s) != fmi2OK) return fmi2Error; /* one it could not restore */
    if (!(stored = state_storage(s, FMUstate))) return fail(s, "%s: out of memory", f);
    memcpy(&stored->snapshot, &s->s, sizeof s->s);
    stored->header = make_header(s, &stored->snapshot);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    const char *f = "fmi2SetFMUstate";
    Instance *s = enter(c, f, ANY_STATE);
    const StoredState *stored = (const StoredState *)FMUstate;
    if (!s) return fmi2Error;
    if (!stored) return fail(s, "%s: FMUstate must not be NULL", f);
    if (check_header(s, f, stored) != fmi2OK || check_snapshot(s, f, &stored->snapshot) != fmi2OK) {
        return fmi2Error;
    }
    memcpy(&s->s, &stored->snapshot, sizeof s->s);
    s->dirty = true;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *s = enter(c, "fmi2FreeFMUstate", ANY_STATE);
    if (!s) return fmi2Error;
    if (FMUstate && *FMUstate) {
        s->cb.freeMemory(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate,
                                                  size_t *size) {
    Instance *s = enter(c, "fmi2SerializedFMUstateSize", ANY_STATE);
    (void)FMUstate;
    if (!s) return fmi2Error;
    *size = sizeof(StoredState);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                             fmi2Byte serializedState[], size_t size) {
    const char *f = "fmi2SerializeFMUstate";
    Instance *s = enter(c, f, ANY_STATE);
    if (!s) return fmi2Error;
    if (!FMUstate) return fail(s, "%s: FMUstate must not be NULL", f);
    if (size != sizeof(StoredState)) {
        return fail(s, "%s: the buffer has %lu bytes, the FMU state %lu", f,
                    (unsigned long)size, (unsigned long)sizeof(StoredState));
    }
    memcpy(serializedState, FMUstate, sizeof(StoredState));
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                               size_t size, fmi2FMUstate *FMUstate) {
    const char *f = "fmi2DeSerializeFMUstate";
    Instance *s = enter(c, f, ANY_STATE);
    StoredState copy, *stored;
    if (!s) return fmi2Error;
    if (!FMUstate) return fail(s, "%s: FMUstate must not be NULL", f);
    if (!serializedState) return fail(s, "%s: serializedState must not be NULL", f);
    if (size != sizeof(StoredState)) {
        return fail(s, "%s: the data has %lu bytes, an FMU state of this model %lu", f,
                    (unsigned long)size, (unsigned long)sizeof(StoredState));
    }
    memcpy(&copy, serializedState, sizeof copy); /* the buffer may be unaligned */
    if (check_header(s, f, &copy) != fmi2OK || check_snapshot(s, f, &copy.snapshot) != fmi2OK) {
        return fmi2Error;
    }
    if (!(stored = state_storage(s, FMUstate))) return fail(s, "%s: out of memory", f);
    memcpy(stored, &copy, sizeof copy);
    return fmi2OK;
}

/* ---------------------------------------------------------------------------------------
 * Partial derivatives
 * ------------------------------------------------------------------------------------- */

/* One row of the Jacobian: an unknown's derivatives by the states and by the inputs. */
typedef struct {
    const double *dx, *du;
} Row;

static bool unknown_row(const Instance *s, fmi2ValueReference vr, Row *row) {
    size_t k = index_of(vr, DERIVATIVE_VR, NX);
    if (k < NX) {
        row->dx = s->dfdx + k * NX;
        row->du = s->dfdu + k * NU;
        return true;
    }
    k = index_of(vr, OUTPUT_VR, NY);
    if (k < NY) {
        row->dx = s->dydx + k * NX;
        row->du = s->dydu + k * NU;
        return true;
    }
    return false;
}

static bool known_entry(Row row, fmi2ValueReference vr, double *value) {
    size_t k = index_of(vr, STATE_VR, NX);
    if (k < NX) {
        *value = row.dx[k];
        return true;
    }
    k = index_of(vr, INPUT_VR, NU);
    if (k < NU) {
        *value = row.du[k];
        return true;
    }
    return false;
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                                    const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown,
                                                    const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[],
                                                    fmi2Real dvUnknown[]) {
    const char *f = "fmi2GetDirectionalDerivative";
    Instance *s = enter(c, f, MASK_GET);
    size_t i, j;
    if (!s || update(s, f) != fmi2OK) return fmi2Error;
    for (j = 0; j < nKnown; j++) {
        if (!isfinite(dvKnown[j])) {
            return fail(s, "%s: dvKnown of \"%s\" = %g is not finite", f, real_name(vKnown_ref[j]),
                        dvKnown[j]);
        }
    }
    model_jacobian(&s->s.m, s->dfdx, s->dfdu, s->dydx, s->dydu, NULL, NULL);
    for (i = 0; i < nUnknown; i++) {
        Row row;
        if (!unknown_row(s, vUnknown_ref[i], &row)) {
            return fail(s, "%s: unknown %u (\"%s\") is neither a state derivative nor an output",
                        f, (unsigned)vUnknown_ref[i], real_name(vUnknown_ref[i]));
        }
        dvUnknown[i] = 0.0;
        for (j = 0; j < nKnown; j++) {
            double partial;
            if (!known_entry(row, vKnown_ref[j], &partial)) {
                return fail(s, "%s: known %u (\"%s\") is neither a state nor an input", f,
                            (unsigned)vKnown_ref[j], real_name(vKnown_ref[j]));
            }
            dvUnknown[i] += partial * dvKnown[j];
        }
        if (!isfinite(dvUnknown[i])) {
            return fail(s, "%s: the derivative of \"%s\" is not finite (%g)", f,
                        real_name(vUnknown_ref[i]), dvUnknown[i]);
        }
    }
    return fmi2OK;
}

/* ---------------------------------------------------------------------------------------
 * Co-Simulation
 * ------------------------------------------------------------------------------------- */

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c,
                                                   const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[],
                                                   const fmi2Real value[]) {
    const char *f = "fmi2SetRealInputDerivatives";
    Instance *s = enter(c, f, CS_ONLY | INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE);
    size_t i;
    if (!s) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (index_of(vr[i], INPUT_VR, NU) == NU) {
            return fail(s, "%s: %u (\"%s\") is not an input", f, (unsigned)vr[i],
                        real_name(vr[i]));
        }
        if (order[i] != 1) {
            return fail(s, "%s: order %d of \"%s\" is not supported (only 1)", f, (int)order[i],
                        real_name(vr[i]));
        }
        if (!isfinite(value[i])) {
            return fail(s, "%s: the derivative of \"%s\" is not finite", f, real_name(vr[i]));
        }
    }
    for (i = 0; i < nvr; i++) s->s.udot[index_of(vr[i], INPUT_VR, NU)] = value[i];
    return fmi2OK;
}

/* dy/dt = dydx*f + dydu*udot + dydt at the current point. */
FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c,
                                                    const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[],
                                                    fmi2Real value[]) {
    const char *f = "fmi2GetRealOutputDerivatives";
    Instance *s = enter(c, f, CS_ONLY | STEP_COMPLETE | TERMINATED | ERROR_STATE);
    size_t i, k;
    if (!s || update(s, f) != fmi2OK) return fmi2Error;
    model_jacobian(&s->s.m, NULL, NULL, s->dydx, s->dydu, NULL, s->dydt);
    for (i = 0; i < nvr; i++) {
        const size_t j = index_of(vr[i], OUTPUT_VR, NY);
        if (j == NY) {
            return fail(s, "%s: %u (\"%s\") is not an output", f, (unsigned)vr[i],
                        real_name(vr[i]));
        }
        if (order[i] != 1) {
            return fail(s, "%s: order %d of \"%s\" is not supported (maxOutputDerivativeOrder = 1)",
                        f, (int)order[i], real_name(vr[i]));
        }
        value[i] = s->dydt[j];
        for (k = 0; k < NX; k++) value[i] += s->dydx[j * NX + k] * s->s.m.r[DERIVATIVE_VR[k]];
        for (k = 0; k < NU; k++) value[i] += s->dydu[j * NU + k] * s->s.udot[k];
        if (!isfinite(value[i])) {
            return fail(s, "%s: the derivative of \"%s\" is not finite (%g)", f, real_name(vr[i]),
                        value[i]);
        }
    }
    return fmi2OK;
}

/* Time, states and linearly extrapolated inputs of an integrator point. */
static void set_point(Instance *s, double t, const double *x) {
    size_t k;
    s->s.m.time = t;
    for (k = 0; k < NX; k++) s->s.m.r[STATE_VR[k]] = x[k];
    for (k = 0; k < NU; k++) {
        s->s.m.r[INPUT_VR[k]] = s->u_step[k] + s->s.udot[k] * (t - s->t_step);
    }
}

static int rhs(void *ctx, double t, const double *x, double *dx) {
    Instance *s = (Instance *)ctx;
    size_t k;
    set_point(s, t, x);
    model_evaluate(&s->s.m);
    for (k = 0; k < NX; k++) dx[k] = s->s.m.r[DERIVATIVE_VR[k]];
    return 0;
}

/* f_t = dfdt + dfdu*udot: the inputs move with time during the step. */
static int jacobian(void *ctx, double t, const double *x, double *dfdx, double *ft) {
    Instance *s = (Instance *)ctx;
    size_t i, k;
    set_point(s, t, x);
    model_jacobian(&s->s.m, dfdx, s->dfdu, NULL, NULL, s->dfdt, NULL);
    for (i = 0; i < NX; i++) {
        ft[i] = s->dfdt[i];
        for (k = 0; k < NU; k++) ft[i] += s->dfdu[i * NU + k] * s->s.udot[k];
    }
    return 0;
}

/* model.h leaves open whether the indicators read algebraic variables: evaluate first. */
static int indicators(void *ctx, double t, const double *x, double *z) {
    Instance *s = (Instance *)ctx;
    set_point(s, t, x);
    model_evaluate(&s->s.m);
    model_event_indicators(&s->s.m, z);
    return 0;
}

/* ... and at the end of every accepted integrator step. */
static void on_step(void *ctx, double t, const double *x) {
    Instance *s = (Instance *)ctx;
    size_t k;
    if (NT == 0) return;
    set_point(s, t, x);
    model_evaluate(&s->s.m);
    for (k = 0; k < NT; k++) {
        const double v = s->s.m.r[TRACKED_VR[k]];
        if (v < s->s.m.r[LOW_VR[k]]) s->s.m.r[LOW_VR[k]] = v;
        if (v > s->s.m.r[HIGH_VR[k]]) s->s.m.r[HIGH_VR[k]] = v;
    }
}

static void on_event(void *ctx, double t) {
    log_debug((const Instance *)ctx, fmi2OK, LOG_EVENTS, "fmi2DoStep: kink located at t = %.17g",
              t);
}

static fmi2Status integrate(Instance *s, double t0, double t1) {
    Rodas4Problem p;
    char msg[MESSAGE_SIZE];
    double t = t0;
    size_t k;

    p.n = NX;
    p.nz = NZ;
    p.ctx = s;
    p.rhs = rhs;
    p.jacobian = jacobian;
    p.indicators = indicators;
    p.on_event = on_event;
    p.on_step = on_step;
    p.rtol = s->s.m.r[VR_RTOL];
    p.atol = s->s.m.r[VR_ATOL];
    p.nominal = STATE_NOMINAL;
    p.max_steps = MAX_STEPS;
    p.work = s->work;
    p.pivot = s->pivot;

    s->t_step = t0;
    for (k = 0; k < NU; k++) s->u_step[k] = s->s.m.r[INPUT_VR[k]];
    for (k = 0; k < NX; k++) s->x[k] = s->s.m.r[STATE_VR[k]];
    if (NT > 0) { /* the outputs at the step's start, with the inputs given for it */
        set_point(s, t0, s->x);
        model_evaluate(&s->s.m);
        track_from_here(s);
    }

    if (rodas4_integrate(&p, &s->s.h, &s->stats, &t, t1, s->x, msg, sizeof msg) != 0) {
        set_point(s, t, s->x);
        s->dirty = true;
        return fail(s, "fmi2DoStep: %s", msg);
    }
    set_point(s, t1, s->x);
    s->dirty = true;
    s->s.last_successful_time = t1;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    const char *f = "fmi2DoStep";
    Instance *s = enter(c, f, CS_ONLY | STEP_COMPLETE);
    const double t0 = currentCommunicationPoint, h = communicationStepSize, t1 = t0 + h;
    size_t k;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!s) return fmi2Error;
    if (!isfinite(t0)) return fail(s, "%s: currentCommunicationPoint = %g is not finite", f, t0);
    if (fabs(t0 - s->s.m.time) > TIME_TOLERANCE(t0)) {
        return fail(s, "%s: currentCommunicationPoint = %.17g is not the time of the instance, %.17g",
                    f, t0, s->s.m.time);
    }
    if (!isfinite(h)) return fail(s, "%s: communicationStepSize = %g is not finite", f, h);
    if (!(h > 0.0)) return fail(s, "%s: communicationStepSize = %g must be positive", f, h);
    if (!isfinite(t1)) return fail(s, "%s: the step to t = %g is not finite", f, t1);
    for (k = 0; k < NU; k++) {
        const double u = s->s.m.r[INPUT_VR[k]] + s->s.udot[k] * h;
        if (!isfinite(u)) {
            return fail(s, "%s: input \"%s\" extrapolated with its derivative %g to t = %.17g is "
                        "not finite", f, real_name(INPUT_VR[k]), s->s.udot[k], t1);
        }
    }
    if (s->s.stop_time_defined && t1 > s->s.stop_time + TIME_TOLERANCE(s->s.stop_time)) {
        return fail(s, "%s: the step to t = %.17g passes the stop time %.17g", f, t1,
                    s->s.stop_time);
    }
    log_debug(s, fmi2OK, LOG_ALL, "%s: t = %.17g, h = %.17g", f, t0, h);
    return integrate(s, t0, t1);
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) {
    Instance *s = enter(c, "fmi2CancelStep", CS_ONLY | ANY_STATE);
    if (!s) return fmi2Error;
    return fail(s, "fmi2CancelStep: fmi2DoStep never returns fmi2Pending "
                   "(canRunAsynchronuously = false)");
}

/* A status kind the instance cannot provide: fmi2Discard, as the standard says. */
static fmi2Status no_status(Instance *s, const char *f, fmi2StatusKind kind) {
    log_debug(s, fmi2Discard, LOG_ALL, "%s: status kind %d is not available", f, (int)kind);
    return fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind kind,
                                     fmi2Status *value) {
    Instance *s = enter(c, "fmi2GetStatus", MASK_CS_STATUS);
    (void)value;
    if (!s) return fmi2Error;
    return no_status(s, "fmi2GetStatus", kind);
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind,
                                         fmi2Real *value) {
    Instance *s = enter(c, "fmi2GetRealStatus", MASK_CS_STATUS);
    if (!s) return fmi2Error;
    if (kind != fmi2LastSuccessfulTime) return no_status(s, "fmi2GetRealStatus", kind);
    *value = s->s.last_successful_time;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind kind,
                                            fmi2Integer *value) {
    Instance *s = enter(c, "fmi2GetIntegerStatus", MASK_CS_STATUS);
    (void)value;
    if (!s) return fmi2Error;
    return no_status(s, "fmi2GetIntegerStatus", kind);
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind kind,
                                            fmi2Boolean *value) {
    Instance *s = enter(c, "fmi2GetBooleanStatus", MASK_CS_STATUS);
    if (!s) return fmi2Error;
    if (kind != fmi2Terminated) return no_status(s, "fmi2GetBooleanStatus", kind);
    *value = fmi2False; /* the model never asks to terminate */
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind kind,
                                           fmi2String *value) {
    Instance *s = enter(c, "fmi2GetStringStatus", MASK_CS_STATUS);
    (void)value;
    if (!s) return fmi2Error;
    return no_status(s, "fmi2GetStringStatus", kind);
}

/* ---------------------------------------------------------------------------------------
 * Model Exchange
 * ------------------------------------------------------------------------------------- */

static fmi2Status check_count(Instance *s, const char *f, size_t n, size_t expected,
                              const char *what) {
    if (n == expected) return fmi2OK;
    return fail(s, "%s: %lu %s requested, the model has %lu", f, (unsigned long)n, what,
                (unsigned long)expected);
}

FMI2_Export fmi2Status fmi2EnterEventMode(fmi2Component c) {
    Instance *s = enter(c, "fmi2EnterEventMode", ME_ONLY | EVENT_MODE | CONTINUOUS_TIME_MODE);
    if (!s) return fmi2Error;
    log_debug(s, fmi2OK, LOG_EVENTS, "fmi2EnterEventMode at t = %.17g", s->s.m.time);
    s->s.state = EVENT_MODE;
    return fmi2OK;
}

/* Kinks change no discrete state: nothing to iterate. */
FMI2_Export fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    Instance *s = enter(c, "fmi2NewDiscreteStates", ME_ONLY | EVENT_MODE);
    if (!s) return fmi2Error;
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    Instance *s = enter(c, "fmi2EnterContinuousTimeMode", ME_ONLY | EVENT_MODE);
    if (!s) return fmi2Error;
    s->s.state = CONTINUOUS_TIME_MODE;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                                   fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi2Boolean *enterEventMode,
                                                   fmi2Boolean *terminateSimulation) {
    Instance *s = enter(c, "fmi2CompletedIntegratorStep", ME_ONLY | CONTINUOUS_TIME_MODE);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!s) return fmi2Error;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    Instance *s = enter(c, "fmi2SetTime", ME_ONLY | EVENT_MODE | CONTINUOUS_TIME_MODE);
    if (!s) return fmi2Error;
    if (!isfinite(time)) return fail(s, "fmi2SetTime: time = %g is not finite", time);
    s->s.m.time = time;
    s->dirty = true;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    const char *f = "fmi2SetContinuousStates";
    Instance *s = enter(c, f, ME_ONLY | CONTINUOUS_TIME_MODE);
    size_t k;
    if (!s || check_count(s, f, nx, NX, "states") != fmi2OK) return fmi2Error;
    for (k = 0; k < NX; k++) {
        if (!isfinite(x[k])) {
            return fail(s, "%s: state \"%s\" = %g is not finite", f, real_name(STATE_VR[k]), x[k]);
        }
    }
    for (k = 0; k < NX; k++) s->s.m.r[STATE_VR[k]] = x[k];
    s->dirty = true;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    const char *f = "fmi2GetDerivatives";
    Instance *s = enter(c, f, MASK_ME_GET);
    size_t k;
    if (!s || check_count(s, f, nx, NX, "derivatives") != fmi2OK || update(s, f) != fmi2OK) {
        return fmi2Error;
    }
    for (k = 0; k < NX; k++) {
        derivatives[k] = s->s.m.r[DERIVATIVE_VR[k]];
        if (!isfinite(derivatives[k])) {
            return fail(s, "%s: variable \"%s\" is not finite (%g) at t = %.17g", f,
                        real_name(DERIVATIVE_VR[k]), derivatives[k], s->s.m.time);
        }
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[],
                                              size_t ni) {
    const char *f = "fmi2GetEventIndicators";
    Instance *s = enter(c, f, MASK_ME_GET);
    size_t k;
    if (!s || check_count(s, f, ni, NZ, "event indicators") != fmi2OK || update(s, f) != fmi2OK) {
        return fmi2Error;
    }
    if (NZ > 0) model_event_indicators(&s->s.m, eventIndicators);
    for (k = 0; k < NZ; k++) {
        if (!isfinite(eventIndicators[k])) {
            return fail(s, "%s: event indicator %lu is not finite (%g) at t = %.17g", f,
                        (unsigned long)k, eventIndicators[k], s->s.m.time);
        }
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    const char *f = "fmi2GetContinuousStates";
    Instance *s = enter(c, f, MASK_ME_GET);
    size_t k;
    if (!s || check_count(s, f, nx, NX, "states") != fmi2OK || update(s, f) != fmi2OK) {
        return fmi2Error;
    }
    for (k = 0; k < NX; k++) {
        x[k] = s->s.m.r[STATE_VR[k]];
        if (!isfinite(x[k])) {
            return fail(s, "%s: state \"%s\" is not finite (%g)", f, real_name(STATE_VR[k]), x[k]);
        }
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[],
                                                         size_t nx) {
    const char *f = "fmi2GetNominalsOfContinuousStates";
    Instance *s = enter(c, f, MASK_ME_GET | INSTANTIATED);
    size_t k;
    if (!s || check_count(s, f, nx, NX, "states") != fmi2OK) return fmi2Error;
    for (k = 0; k < NX; k++) x_nominal[k] = STATE_NOMINAL[k];
    return fmi2OK;
}
