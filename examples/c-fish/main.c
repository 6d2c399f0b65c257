/* Flies the generated default fish controller to the paper's 8 targets from C, through the
 * header tsov_robotic_fish_default.h and the static library libtsov_fish.a, and prints the
 * same transcript as the Rust firmware's host build (examples/embedded, `fish-m4`): one line
 * per control step ("k converged iterations X Y psi u v omega u1 u2") and one per flight
 * ("end XT YT distance D speed S"), every number in the shortest form that reads back to
 * the same double, exactly as Rust's `{:?}` prints it. check.sh requires the two to be equal
 * byte for byte.
 *
 * The plant is the spec's own dynamics (tsov_robotic_fish_default_dynamics) with its default
 * parameters, integrated by classical RK4 in 100 steps per control period, written here in
 * the same order of operations as the Rust host. Compile with -ffp-contract=off: a fused
 * multiply-add would round differently from the Rust side, which never fuses.
 *
 * Memory: one static buffer of TSOV_ROBOTIC_FISH_DEFAULT_MAX_SIZE bytes holds the
 * controller; nothing is allocated. Exit status 0 on success, 1 on any error. */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tsov_robotic_fish_default.h"

#define NX TSOV_ROBOTIC_FISH_DEFAULT_NX
#define NU TSOV_ROBOTIC_FISH_DEFAULT_NU
#define NP TSOV_ROBOTIC_FISH_DEFAULT_NP

/* Control steps per target (s) and RK4 steps of the plant per control period. */
enum { STEPS = 100, PLANT_STEPS = 100, TARGETS = 8 };

static const double PAPER_TARGETS[TARGETS][2] = {
    {4.0, 0.0}, {4.0, -4.0}, {0.0, -4.0}, {-4.0, -4.0},
    {-4.0, 0.0}, {-4.0, 4.0}, {0.0, 4.0}, {4.0, 4.0},
};

static _Alignas(TSOV_ROBOTIC_FISH_DEFAULT_ALIGN) unsigned char memory[TSOV_ROBOTIC_FISH_DEFAULT_MAX_SIZE];

/* ---- Rust's `{:?}` for f64 ------------------------------------------------------------ */

/* The shortest decimal significand (digits, no dot) and exponent of the finite, positive
 * `v` that reads back as `v`: the closest such string among the shortest ones, as Rust's
 * (and Ryu's) shortest formatting chooses. `%.*e` gives the correctly rounded p-digit
 * string; when it does not read back (the rounding interval of a power of two is narrower
 * below it), the p-digit neighbour on the other side of `v` is tried. */
static void shortest(double v, char digits[32], int *exponent) {
    char buf[64];
    for (int p = 1; p <= 17; ++p) {
        snprintf(buf, sizeof buf, "%.*e", p - 1, v);
        char *e = strchr(buf, 'e');
        int exp10 = atoi(e + 1);
        int n = 0;
        for (char *c = buf; c < e; ++c) {
            if (*c != '.') digits[n++] = *c;
        }
        digits[n] = '\0';
        if (strtod(buf, NULL) == v) {
            *exponent = exp10;
            return;
        }
        /* The neighbour: one unit in the last digit toward v. */
        int up = strtod(buf, NULL) < v;
        char cand[32];
        memcpy(cand, digits, (size_t)n + 1);
        int i = n - 1, cexp = exp10;
        if (up) {
            while (i >= 0 && cand[i] == '9') cand[i--] = '0';
            if (i >= 0) {
                cand[i]++;
            } else { /* 99..9 + 1 = 100..0: one more power of ten */
                memmove(cand + 1, cand, (size_t)n);
                cand[0] = '1';
                cand[n] = '\0';
                cexp++;
            }
        } else {
            /* The leading digit is not 0, so the borrow stops at i >= 0. */
            while (i > 0 && cand[i] == '0') cand[i--] = '9';
            cand[i]--;
            if (cand[0] == '0') { /* 10..0 - 1 = 09..9: one power of ten less */
                memmove(cand, cand + 1, (size_t)n);
                cand[n - 1] = '9';
                cand[n] = '\0';
                cexp--;
            }
        }
        char back[64];
        snprintf(back, sizeof back, "%c.%se%d", cand[0], cand + 1, cexp);
        if (strtod(back, NULL) == v) {
            memcpy(digits, cand, strlen(cand) + 1);
            *exponent = cexp;
            return;
        }
    }
    /* 17 significant digits always read back: not reached. */
    snprintf(buf, sizeof buf, "%.16e", v);
    *exponent = 0;
    strcpy(digits, buf);
}

/* Writes `v` as Rust's `{:?}` does: decimal with at least one fractional digit when
 * 1e-4 <= |v| < 1e16 or v == 0, else d.ddde-N; "NaN", "inf", "-inf". */
static void rust_debug(double v, char *out, size_t cap) {
    if (isnan(v)) { snprintf(out, cap, "NaN"); return; }
    if (isinf(v)) { snprintf(out, cap, v < 0 ? "-inf" : "inf"); return; }
    const char *sign = signbit(v) ? "-" : "";
    double a = fabs(v);
    if (a == 0.0) { snprintf(out, cap, "%s0.0", sign); return; }
    char d[32];
    int e;
    shortest(a, d, &e);
    size_t n = strlen(d);
    while (n > 1 && d[n - 1] == '0') d[--n] = '\0';
    if (a < 1e-4 || a >= 1e16) {
        if (n == 1) snprintf(out, cap, "%s%ce%d", sign, d[0], e);
        else snprintf(out, cap, "%s%c.%se%d", sign, d[0], d + 1, e);
        return;
    }
    char body[64];
    size_t k = 0;
    if (e >= 0) {
        for (int i = 0; i <= e; ++i) body[k++] = (size_t)i < n ? d[i] : '0';
        body[k++] = '.';
        if ((size_t)e + 1 < n) {
            for (size_t i = (size_t)e + 1; i < n; ++i) body[k++] = d[i];
        } else {
            body[k++] = '0';
        }
    } else {
        body[k++] = '0';
        body[k++] = '.';
        for (int i = 0; i < -e - 1; ++i) body[k++] = '0';
        for (size_t i = 0; i < n; ++i) body[k++] = d[i];
    }
    body[k] = '\0';
    snprintf(out, cap, "%s%s", sign, body);
}

static void print_f64(double v) {
    char buf[64];
    rust_debug(v, buf, sizeof buf);
    fputs(buf, stdout);
}

/* ---- libm's hypot (the Rust libm crate's, itself musl's), for the `end` lines ---------- */

static void sq(double x, double *hi, double *lo) {
    const double split = 134217728. + 1.; /* 0x1p27 + 1 */
    double xc = x * split;
    double xh = x - xc + xc;
    double xl = x - xh;
    *hi = x * x;
    *lo = xh * xh - *hi + 2. * xh * xl + xl * xl;
}

static double libm_hypot(double x, double y) {
    union { double f; uint64_t i; } ux = {x}, uy = {y}, ut;
    ux.i &= (uint64_t)-1 >> 1;
    uy.i &= (uint64_t)-1 >> 1;
    if (ux.i < uy.i) { ut = ux; ux = uy; uy = ut; }
    int64_t ex = (int64_t)(ux.i >> 52), ey = (int64_t)(uy.i >> 52);
    x = ux.f;
    y = uy.f;
    if (ey == 0x7ff) return y;
    if (ex == 0x7ff || uy.i == 0) return x;
    if (ex - ey > 64) return x + y;
    double z = 1.;
    const double p700 = 0x1p700, m700 = 0x1p-700;
    if (ex > 0x3ff + 510) { z = p700; x *= m700; y *= m700; }
    else if (ey < 0x3ff - 450) { z = m700; x *= p700; y *= p700; }
    double hx, lx, hy, ly;
    sq(x, &hx, &lx);
    sq(y, &hy, &ly);
    return z * sqrt(ly + lx + hy + hx);
}

/* ---- the closed loop ----------------------------------------------------------------- */

static const double DEFAULT_PARAMS[NP] = TSOV_ROBOTIC_FISH_DEFAULT_DEFAULT_PARAMS;

static int fail(const char *what, tsov_status s) {
    fprintf(stderr, "error: %s: %s (%s)\n", what, tsov_status_name(s), tsov_status_message(s));
    return 1;
}

/* xdot = f(x, u, p) through the library. */
static int f(const double x[NX], const double u[NU], double xdot[NX]) {
    return tsov_robotic_fish_default_dynamics(x, u, DEFAULT_PARAMS, xdot) != TSOV_OK;
}

/* One RK4 step of length h, in the Rust host's order of operations. */
static int plant_step(double x[NX], const double u[NU], double h) {
    double k1[NX], k2[NX], k3[NX], k4[NX], t[NX];
    if (f(x, u, k1)) return 1;
    for (int i = 0; i < NX; ++i) t[i] = x[i] + 0.5 * h * k1[i];
    if (f(t, u, k2)) return 1;
    for (int i = 0; i < NX; ++i) t[i] = x[i] + 0.5 * h * k2[i];
    if (f(t, u, k3)) return 1;
    for (int i = 0; i < NX; ++i) t[i] = x[i] + h * k3[i];
    if (f(t, u, k4)) return 1;
    for (int i = 0; i < NX; ++i) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    return 0;
}

/* The controller the Rust host flies: runtime defaults with tol_step = tol_stat = 1e-6. */
static tsov_status make_controller(tsov_robotic_fish_default **ctl) {
    tsov_status s = tsov_robotic_fish_default_init(memory, sizeof memory, ctl);
    if (s != TSOV_OK) return s;
    tsov_settings settings;
    s = tsov_robotic_fish_default_default_settings(&settings);
    if (s != TSOV_OK) return s;
    settings.tol_step = 1e-6;
    settings.tol_stat = 1e-6;
    return tsov_robotic_fish_default_set_settings(*ctl, &settings);
}

static int fly(const double target[2]) {
    tsov_robotic_fish_default *ctl;
    tsov_status s = make_controller(&ctl);
    if (s != TSOV_OK) return fail("init", s);
    s = tsov_robotic_fish_default_set_target(ctl, target, TSOV_ROBOTIC_FISH_DEFAULT_NT);
    if (s != TSOV_OK) return fail("set_target", s);
    double x[NX] = {0};
    const double dt = TSOV_ROBOTIC_FISH_DEFAULT_DT;
    const double h = dt / (double)PLANT_STEPS;
    for (int k = 0; k < STEPS; ++k) {
        double u[NU];
        tsov_step_info info;
        s = tsov_robotic_fish_default_step(ctl, x, u, &info);
        if (s != TSOV_OK) return fail("step", s);
        printf("%d %d %u", k, tsov_solve_converged(info.solve_status) ? 1 : 0, info.iterations);
        for (int i = 0; i < NX; ++i) { putchar(' '); print_f64(x[i]); }
        for (int i = 0; i < NU; ++i) { putchar(' '); print_f64(u[i]); }
        putchar('\n');
        for (int j = 0; j < PLANT_STEPS; ++j) {
            if (plant_step(x, u, h)) return fail("dynamics", TSOV_ERR_NULL_POINTER);
        }
    }
    double dist = libm_hypot(target[0] - x[0], target[1] - x[1]);
    double speed = libm_hypot(x[3], x[4]);
    fputs("end ", stdout);
    print_f64(target[0]);
    putchar(' ');
    print_f64(target[1]);
    fputs(" distance ", stdout);
    print_f64(dist);
    fputs(" speed ", stdout);
    print_f64(speed);
    putchar('\n');
    return tsov_robotic_fish_default_deinit(ctl) != TSOV_OK;
}

int main(void) {
    tsov_status s = tsov_robotic_fish_default_check_header();
    if (s != TSOV_OK) return fail("the header does not match the library", s);
    if (tsov_robotic_fish_default_size() > sizeof memory) {
        return fail("controller memory", TSOV_ERR_BUFFER_TOO_SMALL);
    }
    int failed = 0;
    for (int t = 0; t < TARGETS; ++t) failed |= fly(PAPER_TARGETS[t]);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}
