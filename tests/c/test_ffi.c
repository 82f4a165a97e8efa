/*
 * C test of the maizedem C ABI (include/maizedem.h), linked against the static library.
 * Run through tests/c/run.sh, which builds the library and passes the repository root:
 *
 *     test_ffi <repo-root> [scratch-dir]
 *
 * Verifies the built-in cantilever scenario against its analytic answer (the scenario's checks,
 * read through the ABI), the same from TOML text and with a parameter override, state
 * save/load, and the error paths: each error returns its status, leaves a message, and leaves
 * the world usable. Prints one line per check and a summary "N passed, N failed".
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "maizedem.h"

static int g_passed = 0;
static int g_failed = 0;

static void check(int ok, const char *what) {
    if (ok) {
        g_passed++;
        printf("ok   %s\n", what);
    } else {
        g_failed++;
        printf("FAIL %s\n", what);
    }
    fflush(stdout);
}

/* A call must return `want`; on an error status, the last-error message must be non-empty. */
static int expect(MaizedemStatus got, MaizedemStatus want, const char *what) {
    const char *msg = maizedem_last_error_message();
    int ok = got == want;
    if (ok && want != MAIZEDEM_OK) {
        ok = msg != NULL && msg[0] != '\0';
    }
    char line[1024];
    if (want == MAIZEDEM_OK && got == want) {
        snprintf(line, sizeof line, "%s", what);
    } else {
        snprintf(line, sizeof line, "%s -> %s (want %s): \"%.600s\"", what, maizedem_status_name((int)got),
                 maizedem_status_name((int)want), msg ? msg : "(null)");
    }
    check(ok, line);
    return ok;
}

#define CALL(call) expect((call), MAIZEDEM_OK, #call)

/* One engine step must still work (the world stayed usable after an error). */
static void still_usable(MaizedemWorld *w, const char *after) {
    double t0 = -1.0, t1 = -1.0;
    char what[256];
    snprintf(what, sizeof what, "world still steps after %s", after);
    int ok = maizedem_world_time(w, &t0) == MAIZEDEM_OK && maizedem_world_step(w, 1) == MAIZEDEM_OK &&
             maizedem_world_time(w, &t1) == MAIZEDEM_OK && t1 > t0;
    check(ok, what);
}

static char *read_file(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    if (fseek(f, 0, SEEK_END) != 0) {
        fclose(f);
        return NULL;
    }
    long n = ftell(f);
    if (n < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        return NULL;
    }
    char *buf = malloc((size_t)n + 1);
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    if (buf) buf[n] = '\0';
    fclose(f);
    return buf;
}

/*
 * Run a world to the end of its scenario (by `advance_to` or by counting `step`s) and compare
 * every analytic check; returns the value of the first check's output (NAN if none).
 */
static double run_and_verify(MaizedemWorld *w, const char *label, int by_steps) {
    char what[512];
    double duration = 0.0, dt = 0.0, t = 0.0;
    CALL(maizedem_world_duration(w, &duration));
    CALL(maizedem_world_dt(w, &dt));
    snprintf(what, sizeof what, "%s: duration %g s > 0 and dt %g s > 0", label, duration, dt);
    check(duration > 0.0 && dt > 0.0, what);

    if (by_steps) {
        uint64_t n = (uint64_t)ceil(duration / dt - 1e-9);
        snprintf(what, sizeof what, "%s: maizedem_world_step(w, %llu)", label, (unsigned long long)n);
        expect(maizedem_world_step(w, n), MAIZEDEM_OK, what);
    } else {
        snprintf(what, sizeof what, "%s: maizedem_world_advance_to(w, %g)", label, duration);
        expect(maizedem_world_advance_to(w, duration), MAIZEDEM_OK, what);
    }
    CALL(maizedem_world_time(w, &t));
    snprintf(what, sizeof what, "%s: time %.9g s reached the duration %.9g s", label, t, duration);
    check(fabs(t - duration) <= dt * (by_steps ? 1.0 : 1e-6) + 1e-12, what);

    size_t nchecks = 0;
    CALL(maizedem_world_check_count(w, &nchecks));
    snprintf(what, sizeof what, "%s: has %zu analytic check(s)", label, nchecks);
    check(nchecks >= 1, what);

    double first = NAN;
    for (size_t i = 0; i < nchecks; i++) {
        const char *output = NULL, *description = NULL, *unit = "";
        double expected = NAN, tolerance = NAN, value = NAN, via_evaluate = NAN;
        int absolute = -1, passes = -1;
        size_t oi = 0;
        CALL(maizedem_world_check(w, i, &output, &expected, &tolerance, &absolute));
        CALL(maizedem_world_check_description(w, i, &description));
        CALL(maizedem_world_get_output(w, output, &value));
        if (maizedem_world_output_index(w, output, &oi) == MAIZEDEM_OK) {
            maizedem_world_output_unit(w, oi, &unit);
        }
        CALL(maizedem_world_check_evaluate(w, i, &via_evaluate, &passes));
        double err = absolute ? fabs(value - expected) : fabs((value - expected) / expected);
        int ok = isfinite(value) && isfinite(expected) && err <= tolerance;
        snprintf(what, sizeof what, "%s: %s = %.6g %s vs analytic %.6g (%s error %.3g <= %g) [%s]", label, output,
                 value, unit, expected, absolute ? "absolute" : "relative", err, tolerance, description);
        check(ok, what);
        snprintf(what, sizeof what, "%s: maizedem_world_check_evaluate agrees (value, passes = %d)", label, passes);
        check(via_evaluate == value && passes == ok, what);
        if (i == 0) first = value;
    }
    return first;
}

/* Four touching, unbonded spheres in a row: 3 contact pairs, but room for 1. */
static const char *CAPACITY_TOML =
    "[scenario]\n"
    "name = \"too_few_contacts\"\n"
    "description = \"touching spheres with a contact capacity of 1\"\n"
    "duration = 1.0e-4\n"
    "[capacity]\n"
    "contacts = 1\n"
    "[[material]]\n"
    "name = \"grain\"\n"
    "youngs_modulus = 1.0e8\n"
    "poisson_ratio = 0.3\n"
    "density = 1000.0\n"
    "[[interaction]]\n"
    "materials = [\"grain\", \"grain\"]\n"
    "restitution = 0.5\n"
    "static_friction = 0.3\n"
    "[[chain]]\n"
    "name = \"row\"\n"
    "start = [0.0, 0.0, 0.0]\n"
    "direction = [1.0, 0.0, 0.0]\n"
    "count = 4\n"
    "radius = 1.0e-3\n"
    "spacing = 1.9e-3\n"
    "material = \"grain\"\n";

static void test_library(void) {
    const char *v = maizedem_version();
    char what[256];
    snprintf(what, sizeof what, "maizedem_version() = \"%s\"", v ? v : "(null)");
    check(v != NULL && v[0] != '\0', what);
    check(strcmp(maizedem_status_name(MAIZEDEM_ERROR_CAPACITY), "MAIZEDEM_ERROR_CAPACITY") == 0,
          "maizedem_status_name(MAIZEDEM_ERROR_CAPACITY)");
    check(MAIZEDEM_OK == 0 && MAIZEDEM_ERROR_NULL == 1 && MAIZEDEM_ERROR_INTERNAL == 9, "status values are stable");

    size_t n = 0;
    int found = 0;
    CALL(maizedem_builtin_count(&n));
    for (size_t i = 0; i < n; i++) {
        const char *name = NULL;
        if (maizedem_builtin_name(i, &name) == MAIZEDEM_OK && strcmp(name, "cantilever") == 0) found = 1;
    }
    snprintf(what, sizeof what, "%zu built-in scenarios, \"cantilever\" among them", n);
    check(found, what);
    const char *name = NULL;
    expect(maizedem_builtin_name(n, &name), MAIZEDEM_ERROR_INDEX, "maizedem_builtin_name(count)");
}

static void test_cantilever_builtin(void) {
    MaizedemWorld *w = NULL;
    if (!CALL(maizedem_world_create("cantilever", &w))) return;
    const char *name = NULL, *out0 = NULL;
    size_t nout = 0, nin = 0;
    CALL(maizedem_world_name(w, &name));
    check(name && strcmp(name, "cantilever") == 0, "maizedem_world_name = \"cantilever\"");
    CALL(maizedem_world_output_count(w, &nout));
    CALL(maizedem_world_input_count(w, &nin));
    CALL(maizedem_world_output_name(w, 0, &out0));
    check(nout >= 11 && out0 && strcmp(out0, "time") == 0, "outputs start with the standard \"time\"");
    check(nin >= 1, "cantilever has an input");

    run_and_verify(w, "built-in cantilever", 0);

    double *all = malloc(nout * sizeof *all);
    size_t written = 0;
    double t = 0.0;
    CALL(maizedem_world_get_outputs(w, all, nout, &written));
    CALL(maizedem_world_time(w, &t));
    check(written == nout && all[0] == t, "maizedem_world_get_outputs: all outputs, [0] is the time");
    expect(maizedem_world_get_outputs(w, all, nout - 1, &written), MAIZEDEM_ERROR_BUFFER_TOO_SMALL,
           "maizedem_world_get_outputs with a short buffer");
    free(all);
    CALL(maizedem_world_destroy(w));
}

static void test_cantilever_text_and_overrides(const char *root) {
    char path[4096];
    snprintf(path, sizeof path, "%s/lab/scenarios/cantilever.toml", root);
    char *text = read_file(path);
    char what[4200];
    snprintf(what, sizeof what, "read scenario text %s", path);
    check(text != NULL, what);
    if (!text) return;

    MaizedemWorld *w = NULL;
    if (CALL(maizedem_world_create_from_text(text, &w))) {
        run_and_verify(w, "cantilever from TOML text", 1);
        CALL(maizedem_world_destroy(w));
    }

    /* A stiffer beam: the analytic answer follows the override, and the run matches it. */
    double e0 = NAN, e1 = NAN;
    size_t np = 0;
    MaizedemWorld *stiff = NULL;
    if (CALL(maizedem_world_create_with_overrides("cantilever", "bond_class.beam.youngs_modulus = 2e9; ", 42, &stiff))) {
        CALL(maizedem_world_parameter_count(stiff, &np));
        for (size_t i = 0; i < np; i++) {
            const char *pname = NULL, *unit = NULL;
            double value = NAN;
            maizedem_world_parameter(stiff, i, &pname, &value, &unit);
            if (pname && strcmp(pname, "bond_class.beam.youngs_modulus") == 0) e1 = value;
        }
        snprintf(what, sizeof what, "override applied: bond_class.beam.youngs_modulus = %g Pa", e1);
        check(e1 == 2e9, what);
        MaizedemWorld *base = NULL;
        if (CALL(maizedem_world_create_from_text(text, &base))) {
            double x0 = NAN, x1 = NAN;
            maizedem_world_check(base, 0, NULL, &x0, NULL, NULL);
            maizedem_world_check(stiff, 0, NULL, &x1, NULL, NULL);
            e0 = x0 / x1;
            snprintf(what, sizeof what, "stiffer beam: analytic deflection %.4g m -> %.4g m (ratio %.3f, 1..2)", x0,
                     x1, e0);
            check(e0 > 1.0 && e0 <= 2.0 + 1e-9, what);
            CALL(maizedem_world_destroy(base));
        }
        run_and_verify(stiff, "cantilever E_B = 2 GPa (override)", 0);
        CALL(maizedem_world_destroy(stiff));
    }
    MaizedemWorld *bad = (MaizedemWorld *)&np; /* must be reset to NULL on failure */
    expect(maizedem_world_create_with_overrides("cantilever", "no_such.parameter=1", 0, &bad),
           MAIZEDEM_ERROR_UNKNOWN_NAME, "override of an unknown parameter");
    check(bad == NULL, "failed create sets *out = NULL");
    expect(maizedem_world_create_with_overrides("cantilever", "bond_class.beam.youngs_modulus", 0, &bad),
           MAIZEDEM_ERROR_PARSE, "override without '='");
    expect(maizedem_world_create_with_overrides("cantilever", "bond_class.beam.youngs_modulus=nan", 0, &bad),
           MAIZEDEM_ERROR_INVALID, "override to NaN");
    free(text);
}

static void test_state(MaizedemWorld *w) {
    size_t size = 0, written = 0, needed = 0;
    CALL(maizedem_world_state_size(w, &size));
    check(size > 0, "state size > 0");
    expect(maizedem_world_save_state(w, NULL, 0, &needed), MAIZEDEM_ERROR_BUFFER_TOO_SMALL,
           "save_state into no buffer reports the size");
    check(needed == size, "  ... and *written = state size");
    uint8_t *snap = malloc(size);
    uint8_t *bad = malloc(size);
    CALL(maizedem_world_save_state(w, snap, size, &written));
    check(written == size, "save_state wrote state_size bytes");

    /* Reproducible: step, restore, step again -> same outputs bit for bit. */
    double a = NAN, b = NAN, ta = NAN, tb = NAN;
    CALL(maizedem_world_step(w, 200));
    maizedem_world_get_output(w, "tip_deflection", &a);
    maizedem_world_time(w, &ta);
    CALL(maizedem_world_load_state(w, snap, written));
    CALL(maizedem_world_step(w, 200));
    maizedem_world_get_output(w, "tip_deflection", &b);
    maizedem_world_time(w, &tb);
    check(a == b && ta == tb, "restored state continues bit-identically");

    /* Corrupted: flip one byte in the middle. */
    memcpy(bad, snap, written);
    bad[written / 2] ^= 0x5a;
    double before = NAN, after = NAN;
    maizedem_world_time(w, &before);
    expect(maizedem_world_load_state(w, bad, written), MAIZEDEM_ERROR_STATE, "load of a corrupted state buffer");
    maizedem_world_time(w, &after);
    check(before == after, "  ... leaves the world unchanged");
    still_usable(w, "a corrupted state");
    expect(maizedem_world_load_state(w, snap, written / 3), MAIZEDEM_ERROR_STATE, "load of a truncated state buffer");
    still_usable(w, "a truncated state");
    expect(maizedem_world_load_state(w, NULL, written), MAIZEDEM_ERROR_NULL, "load_state(NULL buffer)");
    free(bad);
    free(snap);
}

static void test_errors(void) {
    MaizedemWorld *w = NULL;
    if (!CALL(maizedem_world_create("cantilever", &w))) return;
    CALL(maizedem_world_step(w, 10));
    double v = 0.0;
    size_t n = 0;
    const char *s = NULL;

    /* NULL handle and NULL arguments. */
    expect(maizedem_world_step(NULL, 1), MAIZEDEM_ERROR_NULL, "maizedem_world_step(NULL, 1)");
    expect(maizedem_world_time(NULL, &v), MAIZEDEM_ERROR_NULL, "maizedem_world_time(NULL, &t)");
    expect(maizedem_world_get_output(NULL, "time", &v), MAIZEDEM_ERROR_NULL, "maizedem_world_get_output(NULL, ...)");
    expect(maizedem_world_time(w, NULL), MAIZEDEM_ERROR_NULL, "maizedem_world_time(w, NULL)");
    expect(maizedem_world_get_output(w, NULL, &v), MAIZEDEM_ERROR_NULL, "maizedem_world_get_output(w, NULL name)");
    MaizedemWorld *other = (MaizedemWorld *)&n; /* garbage: must be reset to NULL */
    expect(maizedem_world_create(NULL, &other), MAIZEDEM_ERROR_NULL, "maizedem_world_create(NULL name)");
    check(other == NULL, "  ... and *out = NULL");
    expect(maizedem_world_create("cantilever", NULL), MAIZEDEM_ERROR_NULL, "maizedem_world_create(name, NULL out)");
    expect(maizedem_world_destroy(NULL), MAIZEDEM_ERROR_NULL, "maizedem_world_destroy(NULL)");
    still_usable(w, "NULL arguments");

    /* Malformed scenario text. */
    MaizedemWorld *x = NULL;
    expect(maizedem_world_create_from_text("[scenario\nname = ", &x), MAIZEDEM_ERROR_PARSE, "malformed TOML");
    check(x == NULL, "  ... no world");
    expect(maizedem_world_create_from_text("[scenario]\nname = \"x\"\nno_such_field = 1\n", &x), MAIZEDEM_ERROR_PARSE,
           "unknown field in scenario text");
    expect(maizedem_world_create("no_such_builtin_or_file", &x), MAIZEDEM_ERROR_UNKNOWN_NAME,
           "unknown built-in scenario name");
    still_usable(w, "bad scenarios");

    /* Capacity exceeded: at creation or at the first step. */
    MaizedemStatus st = maizedem_world_create_from_text(CAPACITY_TOML, &x);
    if (st == MAIZEDEM_OK) {
        st = maizedem_world_step(x, 1);
        expect(st, MAIZEDEM_ERROR_CAPACITY, "contacts capacity 1 with 3 touching pairs (first step)");
        double t = -1.0;
        expect(maizedem_world_time(x, &t), MAIZEDEM_OK, "  ... the world still answers");
        check(t == 0.0, "  ... and stayed at t = 0");
        CALL(maizedem_world_destroy(x));
        x = NULL;
    } else {
        expect(st, MAIZEDEM_ERROR_CAPACITY, "contacts capacity 1 with 3 touching pairs (create)");
    }
    still_usable(w, "capacity exceeded");

    /* Unknown names and out-of-range indices. */
    expect(maizedem_world_get_output(w, "no_such_output", &v), MAIZEDEM_ERROR_UNKNOWN_NAME, "unknown output name");
    still_usable(w, "an unknown output");
    expect(maizedem_world_set_input(w, "no_such_input", 1.0), MAIZEDEM_ERROR_UNKNOWN_NAME, "unknown input name");
    CALL(maizedem_world_output_count(w, &n));
    expect(maizedem_world_get_output_at(w, n, &v), MAIZEDEM_ERROR_INDEX, "output index == count");
    expect(maizedem_world_output_name(w, n, &s), MAIZEDEM_ERROR_INDEX, "output name index == count");
    expect(maizedem_world_get_output(w, "\xff\xfe", &v), MAIZEDEM_ERROR_INVALID, "output name not UTF-8");
    still_usable(w, "bad indices");

    /* Invalid values. */
    double f0 = NAN, f1 = NAN;
    CALL(maizedem_world_get_input(w, "tip_force_y", &f0));
    expect(maizedem_world_set_input(w, "tip_force_y", NAN), MAIZEDEM_ERROR_INVALID, "NaN input");
    expect(maizedem_world_set_input_at(w, 0, INFINITY), MAIZEDEM_ERROR_INVALID, "infinite input (by index)");
    CALL(maizedem_world_get_input(w, "tip_force_y", &f1));
    check(f0 == f1, "  ... the input kept its value");
    still_usable(w, "a NaN input");
    CALL(maizedem_world_set_input(w, "tip_force_y", -2.0e-3));
    CALL(maizedem_world_get_input(w, "tip_force_y", &f1));
    check(f1 == -2.0e-3, "set_input / get_input round trip");
    expect(maizedem_world_advance(w, -1.0), MAIZEDEM_ERROR_INVALID, "advance by a negative step");
    expect(maizedem_world_advance(w, NAN), MAIZEDEM_ERROR_INVALID, "advance by NaN");
    expect(maizedem_world_advance_to(w, NAN), MAIZEDEM_ERROR_INVALID, "advance_to NaN");
    still_usable(w, "bad steps");
    double dt = 0.0, t0 = 0.0, t1 = 0.0;
    CALL(maizedem_world_dt(w, &dt));
    CALL(maizedem_world_time(w, &t0));
    CALL(maizedem_world_advance(w, 2.5 * dt));
    CALL(maizedem_world_time(w, &t1));
    check(fabs((t1 - t0) - 2.5 * dt) < 1e-9 * dt + 1e-15, "advance(2.5 dt) moves time by 2.5 dt");
    expect(maizedem_world_advance_to(w, t0), MAIZEDEM_ERROR_INVALID, "advance_to a time in the past");
    CALL(maizedem_world_time(w, &t0));
    check(t0 == t1, "  ... leaves the time where it was");
    CALL(maizedem_world_advance_to(w, t1));
    still_usable(w, "advance_to the past");

    test_state(w);
    CALL(maizedem_world_destroy(w));
}

/* VTK output into `dir` (a scratch folder), and an I/O error for a folder that does not exist. */
static void test_vtk(const char *dir) {
    MaizedemWorld *w = NULL;
    if (!CALL(maizedem_world_create("cantilever", &w))) return;
    char stem[4096];
    snprintf(stem, sizeof stem, "%s/cantilever", dir);
    CALL(maizedem_world_write_vtk(w, stem));
    snprintf(stem, sizeof stem, "%s/no/such/folder/cantilever", dir);
    expect(maizedem_world_write_vtk(w, stem), MAIZEDEM_ERROR_IO, "write_vtk into a missing folder");
    still_usable(w, "an I/O error");
    CALL(maizedem_world_destroy(w));
}

/* Thread count: a new world steps on one thread; 1, 2 and all cores give bit-identical
 * states after a run that breaks bonds (tensile_break). */
static void test_threads(void) {
    const unsigned counts[3] = {1, 2, 0};
    uint8_t *states[3] = {NULL, NULL, NULL};
    size_t sizes[3] = {0, 0, 0};
    char what[256];
    for (int k = 0; k < 3; k++) {
        MaizedemWorld *w = NULL;
        if (!CALL(maizedem_world_create("tensile_break", &w))) return;
        uint32_t threads = 0;
        CALL(maizedem_world_threads(w, &threads));
        snprintf(what, sizeof what, "a new world steps on one thread (threads = %u)", threads);
        check(threads == 1, what);
        CALL(maizedem_world_set_threads(w, counts[k]));
        CALL(maizedem_world_threads(w, &threads));
        snprintf(what, sizeof what, "set_threads(%u) -> threads = %u", counts[k], threads);
        check(counts[k] == 0 ? threads >= 1 : threads == counts[k], what);
        double duration = 0.0;
        CALL(maizedem_world_duration(w, &duration));
        CALL(maizedem_world_advance_to(w, duration));
        size_t written = 0;
        CALL(maizedem_world_state_size(w, &sizes[k]));
        states[k] = malloc(sizes[k]);
        CALL(maizedem_world_save_state(w, states[k], sizes[k], &written));
        CALL(maizedem_world_destroy(w));
    }
    for (int k = 1; k < 3; k++) {
        snprintf(what, sizeof what, "threads %u (0: one per core) gives the state of one thread, bit for bit", counts[k]);
        check(sizes[k] == sizes[0] && memcmp(states[k], states[0], sizes[0]) == 0, what);
    }
    expect(maizedem_world_set_threads(NULL, 1), MAIZEDEM_ERROR_NULL, "set_threads(NULL world)");
    for (int k = 0; k < 3; k++) free(states[k]);
}

/* The memory budget: a chain of 1e11 spheres (27 TB of buffers) and a stalk over a 1 MB budget
 * are refused with MAIZEDEM_ERROR_CAPACITY naming the budget, not an abort of this process. */
static void test_memory_budget(void) {
    char toml[2048], what[256];
    const char *at = strstr(CAPACITY_TOML, "count = 4\n");
    snprintf(toml, sizeof toml, "%.*scount = 100000000000\n%s", (int)(at - CAPACITY_TOML), CAPACITY_TOML,
             at + strlen("count = 4\n"));
    uint64_t budget = 0;
    CALL(maizedem_memory_budget(&budget));
    snprintf(what, sizeof what, "the default budget (%.2f GB) is above 64 MB", budget * 1e-9);
    check(budget > (64u << 20), what);
    MaizedemWorld *x = NULL;
    expect(maizedem_world_create_from_text(toml, &x), MAIZEDEM_ERROR_CAPACITY, "a chain of 1e11 spheres");
    check(x == NULL && strstr(maizedem_last_error_message(), "memory budget") != NULL, "  ... no world, and the message names the memory budget");
    CALL(maizedem_set_memory_budget(1u << 20));
    expect(maizedem_world_create("SC?internode=4", &x), MAIZEDEM_ERROR_CAPACITY, "a stalk sample over a 1 MB budget");
    check(x == NULL, "  ... no world");
    CALL(maizedem_set_memory_budget(0));
    CALL(maizedem_memory_budget(&budget));
    check(budget > (64u << 20), "budget 0 restores the default");
    if (CALL(maizedem_world_create("SC?internode=4", &x))) CALL(maizedem_world_destroy(x));
}

/* Physical validation at build: each bad value of CAPACITY_TOML's material, interaction and
 * chain is MAIZEDEM_ERROR_INVALID with a message naming the field and what it must be. */
static void test_physical_validation(void) {
    static const struct { const char *line, *bad, *field; } cases[] = {
        {"youngs_modulus = 1.0e8\n", "youngs_modulus = -1.0e8\n", "material.youngs_modulus"},
        {"youngs_modulus = 1.0e8\n", "youngs_modulus = nan\n", "material.youngs_modulus"},
        {"poisson_ratio = 0.3\n", "poisson_ratio = 0.5\n", "material.poisson_ratio"},
        {"density = 1000.0\n", "density = 0.0\n", "material.density"},
        {"restitution = 0.5\n", "restitution = 0.0\n", "interaction.restitution"},
        {"restitution = 0.5\n", "restitution = 1.5\n", "interaction.restitution"},
        {"static_friction = 0.3\n", "static_friction = -0.1\n", "interaction.static_friction"},
        {"static_friction = 0.3\n", "static_friction = inf\n", "interaction.static_friction"},
        {"radius = 1.0e-3\n", "radius = 0.0\n", "sphere.radius"},
        {"count = 4\n", "count = 0\n", "count = 0"},
    };
    char toml[2048], what[512];
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        const char *at = strstr(CAPACITY_TOML, cases[k].line);
        if (!at) { check(0, cases[k].line); continue; }
        snprintf(toml, sizeof toml, "%.*s%s%s", (int)(at - CAPACITY_TOML), CAPACITY_TOML, cases[k].bad, at + strlen(cases[k].line));
        MaizedemWorld *x = NULL;
        snprintf(what, sizeof what, "%.*s", (int)strlen(cases[k].bad) - 1, cases[k].bad);
        expect(maizedem_world_create_from_text(toml, &x), MAIZEDEM_ERROR_INVALID, what);
        const char *msg = maizedem_last_error_message();
        snprintf(what, sizeof what, "  ... no world; the message names %s and what it must be", cases[k].field);
        check(x == NULL && strstr(msg, cases[k].field) != NULL && strstr(msg, "must be") != NULL, what);
    }
}

int main(int argc, char **argv) {
    const char *root = argc > 1 ? argv[1] : ".";
    const char *scratch = argc > 2 ? argv[2] : NULL;
    printf("maizedem C ABI test (library %s)\n", maizedem_version());
    test_library();
    test_cantilever_builtin();
    test_cantilever_text_and_overrides(root);
    test_errors();
    test_threads();
    test_memory_budget();
    test_physical_validation();
    if (scratch) test_vtk(scratch);
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed == 0 ? 0 : 1;
}
