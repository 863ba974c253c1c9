/* A minimal FMI 2.0 co-simulation host in C: no Python in the host program.
 *
 * It loads one FMU binary, runs it alone at a fixed step and prints one Real
 * output per step. Used by docs/other-tools.md and tests/fmus/test_c_host.py
 * to show that the pythonfmu FMUs run outside Python masters (the embedded
 * interpreter needs libpython preloaded and the packages on PYTHONPATH).
 *
 *   cc -O2 -o fmi_host fmi_host.c -ldl
 *   fmi_host BINARY.so GUID RESOURCES_URI STEPS STEP_SIZE OUTPUT_VR
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void *fmi2Component;
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, int);
    void *componentEnvironment;
} fmi2CallbackFunctions;

static void logger(void *env, const char *name, int status, const char *category, const char *msg, ...)
{
    va_list args;
    (void)env;
    (void)category;
    va_start(args, msg);
    fprintf(stderr, "[%s status=%d] ", name, status);
    vfprintf(stderr, msg, args);
    fputc('\n', stderr);
    va_end(args);
}

static void *symbol(void *lib, const char *name)
{
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "missing FMI function %s\n", name);
        exit(2);
    }
    return f;
}

int main(int argc, char **argv)
{
    if (argc != 7) {
        fprintf(stderr, "usage: %s BINARY.so GUID RESOURCES_URI STEPS STEP_SIZE OUTPUT_VR\n", argv[0]);
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    fmi2Component (*instantiate)(const char *, int, const char *, const char *, const fmi2CallbackFunctions *,
                                 int, int) = symbol(lib, "fmi2Instantiate");
    int (*setup)(fmi2Component, int, double, double, int, double) = symbol(lib, "fmi2SetupExperiment");
    int (*enter_init)(fmi2Component) = symbol(lib, "fmi2EnterInitializationMode");
    int (*exit_init)(fmi2Component) = symbol(lib, "fmi2ExitInitializationMode");
    int (*do_step)(fmi2Component, double, double, int) = symbol(lib, "fmi2DoStep");
    int (*get_real)(fmi2Component, const unsigned int *, size_t, double *) = symbol(lib, "fmi2GetReal");
    int (*terminate)(fmi2Component) = symbol(lib, "fmi2Terminate");
    void (*free_instance)(fmi2Component) = symbol(lib, "fmi2FreeInstance");

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("c_host", 1 /* fmi2CoSimulation */, argv[2], argv[3], &callbacks, 0, 1);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        return 1;
    }
    int steps = atoi(argv[4]), status = 0;
    double h = atof(argv[5]), y = 0.0;
    unsigned int vr = (unsigned int)strtoul(argv[6], NULL, 10);
    status |= setup(c, 0, 0.0, 0.0, 0, 0.0);
    status |= enter_init(c);
    status |= exit_init(c);
    for (int n = 0; n < steps && status <= 1; n++) {
        status |= do_step(c, n * h, h, 1);
        status |= get_real(c, &vr, 1, &y);
        printf("%.6f %.12g\n", (n + 1) * h, y);
    }
    terminate(c);
    free_instance(c);
    return status > 1;
}
