/* A minimal importer of the fixture FMU's binary, run under valgrind by tests/test_fmu_runtime.py
 * (Python itself is not valgrind-clean). It loads the shared library with dlopen (a test
 * tool, POSIX only) and simulates the fixture once as Co-Simulation and once as Model
 * Exchange, with FMU states, derivatives and a refused call on the way. Exit code 0 when
 * every call returned what it should. */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "config.h" /* the fixture's INSTANTIATION_TOKEN */

/* Value references of tests/runtime/fixture/modelDescription.xml */
enum { VR_M1 = 0, VR_F = 10, VR_X1 = 11, VR_V1 = 12, VR_X2 = 13, VR_V2 = 14, VR_DER_X1 = 15,
       VR_POSITION = 19, VR_FORCE = 20, VR_ACCELERATION = 22 };
#define NX 4

static void *library;
static int failures;

#define CHECK(call) check((call) == fmi2OK, #call, __LINE__)

static void check(int ok, const char *what, int line) {
    if (!ok) {
        fprintf(stderr, "harness.c:%d: %s failed\n", line, what);
        failures++;
    }
}

static void *symbol(const char *name) {
    void *p = dlsym(library, name);
    if (!p) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(1);
    }
    return p;
}

#define FMI(name) ((name##TYPE *)symbol(#name))

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    if (status == fmi2Error) {
        va_list args;
        fprintf(stderr, "[%s %s] ", instance, category);
        va_start(args, message);
        vfprintf(stderr, message, args);
        va_end(args);
        fputc('\n', stderr);
    }
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static fmi2Component instantiate(const char *name, fmi2Type type) {
    fmi2Component c = FMI(fmi2Instantiate)(name, type, INSTANTIATION_TOKEN, "", &callbacks,
                                           fmi2False, fmi2True);
    check(c != NULL, "fmi2Instantiate", __LINE__);
    if (!c) exit(1);
    CHECK(FMI(fmi2SetupExperiment)(c, fmi2False, 0.0, 0.0, fmi2True, 1.0));
    CHECK(FMI(fmi2EnterInitializationMode)(c));
    CHECK(FMI(fmi2ExitInitializationMode)(c));
    return c;
}

/* Co-Simulation steps from step `from` to `to` with a ramp input F = 20 + 50 t. */
static void co_simulate(fmi2Component c, int from, int to, double *position) {
    const fmi2ValueReference f = VR_F, y = VR_POSITION;
    const fmi2Integer order = 1;
    const double h = 1e-3, slope = 50.0;
    int k;
    for (k = from; k < to; k++) {
        const double t = k * h, u = 20.0 + slope * t;
        CHECK(FMI(fmi2SetReal)(c, &f, 1, &u));
        CHECK(FMI(fmi2SetRealInputDerivatives)(c, &f, 1, &order, &slope));
        CHECK(FMI(fmi2DoStep)(c, t, h, fmi2True));
    }
    CHECK(FMI(fmi2GetReal)(c, &y, 1, position));
}

static void co_simulation(void) {
    const fmi2ValueReference outputs[3] = {VR_POSITION, VR_FORCE, VR_ACCELERATION};
    const fmi2ValueReference states[NX] = {VR_X1, VR_V1, VR_X2, VR_V2}, m1 = VR_M1;
    const fmi2Integer orders[3] = {1, 1, 1};
    const double seed[NX] = {1.0, 0.0, 0.0, 0.0}, zero = 0.0;
    fmi2Component c = instantiate("cs", fmi2CoSimulation);
    fmi2FMUstate saved = NULL, restored = NULL;
    double first, second, dy[3], dv[3], last;
    fmi2Byte *buffer;
    size_t size;

    co_simulate(c, 0, 300, &first);
    CHECK(FMI(fmi2GetFMUstate)(c, &saved));
    CHECK(FMI(fmi2SerializedFMUstateSize)(c, saved, &size));
    buffer = (fmi2Byte *)malloc(size);
    CHECK(FMI(fmi2SerializeFMUstate)(c, saved, buffer, size));
    CHECK(FMI(fmi2DeSerializeFMUstate)(c, buffer, size, &restored));
    free(buffer);

    co_simulate(c, 300, 1000, &first);
    CHECK(FMI(fmi2GetRealOutputDerivatives)(c, outputs, 3, orders, dy));
    CHECK(FMI(fmi2GetDirectionalDerivative)(c, outputs, 3, states, NX, seed, dv));
    CHECK(FMI(fmi2GetRealStatus)(c, fmi2LastSuccessfulTime, &last));
    CHECK(FMI(fmi2SetFMUstate)(c, restored));
    co_simulate(c, 300, 1000, &second);
    check(first == second, "bitwise reproduction after fmi2SetFMUstate", __LINE__);
    check(FMI(fmi2SetReal)(c, &m1, 1, &zero) == fmi2Error, "refusing a parameter change after initialization", __LINE__);
    CHECK(FMI(fmi2SetFMUstate)(c, saved));
    co_simulate(c, 300, 1000, &second);
    check(first == second, "recovery from the error state", __LINE__);
    CHECK(FMI(fmi2Terminate)(c));
    CHECK(FMI(fmi2FreeFMUstate)(c, &saved));
    CHECK(FMI(fmi2FreeFMUstate)(c, &restored));
    FMI(fmi2FreeInstance)(c);
    printf("cs position %.17g\n", first);
}

/* Solves a x = b (n x n, row-major) by Gaussian elimination with partial pivoting. */
static void solve(double *a, double *b, int n) {
    int i, j, k;
    for (k = 0; k < n; k++) {
        int p = k;
        for (i = k + 1; i < n; i++) {
            if (fabs(a[i * n + k]) > fabs(a[p * n + k])) p = i;
        }
        for (j = 0; j < n; j++) {
            const double tmp = a[k * n + j];
            a[k * n + j] = a[p * n + j];
            a[p * n + j] = tmp;
        }
        {
            const double tmp = b[k];
            b[k] = b[p];
            b[p] = tmp;
        }
        for (i = k + 1; i < n; i++) {
            const double l = a[i * n + k] / a[k * n + k];
            for (j = k; j < n; j++) a[i * n + j] -= l * a[k * n + j];
            b[i] -= l * b[k];
        }
    }
    for (i = n - 1; i >= 0; i--) {
        for (j = i + 1; j < n; j++) b[i] -= a[i * n + j] * b[j];
        b[i] /= a[i * n + i];
    }
}

/* Linearly implicit Euler (stable for the stiff sub-system); the Jacobian comes from
 * fmi2GetDirectionalDerivative, kinks from the event indicators. */
static void model_exchange(void) {
    const fmi2ValueReference states[NX] = {VR_X1, VR_V1, VR_X2, VR_V2};
    const fmi2ValueReference derivatives[NX] = {VR_DER_X1, VR_DER_X1 + 1, VR_DER_X1 + 2,
                                                VR_DER_X1 + 3};
    const fmi2ValueReference y = VR_POSITION;
    const double h = 1e-4;
    fmi2Component c = instantiate("me", fmi2ModelExchange);
    fmi2EventInfo info;
    double x[NX], f[NX], a[NX * NX], column[NX], z0, z1, position;
    fmi2Boolean enter_event, terminate;
    int step, i, j, events = 0;

    CHECK(FMI(fmi2NewDiscreteStates)(c, &info));
    CHECK(FMI(fmi2EnterContinuousTimeMode)(c));
    CHECK(FMI(fmi2GetEventIndicators)(c, &z0, 1));
    for (step = 0; step < 10000; step++) {
        CHECK(FMI(fmi2GetContinuousStates)(c, x, NX));
        CHECK(FMI(fmi2GetDerivatives)(c, f, NX));
        for (j = 0; j < NX; j++) {
            double seed[NX] = {0.0, 0.0, 0.0, 0.0};
            seed[j] = 1.0;
            CHECK(FMI(fmi2GetDirectionalDerivative)(c, derivatives, NX, states, NX, seed, column));
            for (i = 0; i < NX; i++) a[i * NX + j] = (i == j) - h * column[i];
        }
        for (i = 0; i < NX; i++) f[i] *= h;
        solve(a, f, NX);
        for (i = 0; i < NX; i++) x[i] += f[i];
        CHECK(FMI(fmi2SetTime)(c, (step + 1) * h));
        CHECK(FMI(fmi2SetContinuousStates)(c, x, NX));
        CHECK(FMI(fmi2CompletedIntegratorStep)(c, fmi2True, &enter_event, &terminate));
        CHECK(FMI(fmi2GetEventIndicators)(c, &z1, 1));
        if ((z0 < 0.0) != (z1 < 0.0)) {
            events++;
            CHECK(FMI(fmi2EnterEventMode)(c));
            CHECK(FMI(fmi2NewDiscreteStates)(c, &info));
            CHECK(FMI(fmi2EnterContinuousTimeMode)(c));
        }
        z0 = z1;
    }
    CHECK(FMI(fmi2GetReal)(c, &y, 1, &position));
    CHECK(FMI(fmi2Terminate)(c));
    FMI(fmi2FreeInstance)(c);
    printf("me position %.17g\nme events %d\n", position, events);
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: %s FMU_BINARY\n", argv[0]);
        return 2;
    }
    library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!library) {
        fprintf(stderr, "%s\n", dlerror());
        return 1;
    }
    co_simulation();
    model_exchange();
    dlclose(library);
    return failures == 0 ? 0 : 1;
}
