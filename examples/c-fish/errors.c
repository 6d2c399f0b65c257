/* The error codes of the C API, exercised from C: NULL and misaligned pointers, short
 * buffers, overlapping outputs, uninitialised handles, non-finite states and values, bad
 * indices and every class of bad setting. Each check prints "ok" or "FAIL" with what it
 * checked; the last line is "N passed, N failed" and the exit status is 0 only when none
 * failed.
 *
 * Some checks hand the library misaligned pointers on purpose (the library must refuse them
 * before any access); they are never dereferenced on this side. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "tsov_robotic_fish_default.h"

#define NX TSOV_ROBOTIC_FISH_DEFAULT_NX
#define NU TSOV_ROBOTIC_FISH_DEFAULT_NU
#define NP TSOV_ROBOTIC_FISH_DEFAULT_NP
#define NY TSOV_ROBOTIC_FISH_DEFAULT_NY
#define N TSOV_ROBOTIC_FISH_DEFAULT_N
#define NW TSOV_ROBOTIC_FISH_DEFAULT_NW

typedef tsov_robotic_fish_default fish;

static _Alignas(16) unsigned char memory[TSOV_ROBOTIC_FISH_DEFAULT_MAX_SIZE + 64];
static int passed, failed;

static void expect(const char *what, tsov_status got, tsov_status want) {
    if (got == want) {
        ++passed;
        printf("ok   %-58s %s\n", what, tsov_status_name(got));
    } else {
        ++failed;
        printf("FAIL %-58s got %s, want %s\n", what, tsov_status_name(got), tsov_status_name(want));
    }
}

static void expect_true(const char *what, int cond) {
    expect(what, cond ? TSOV_OK : TSOV_ERR_LENGTH, TSOV_OK);
}

static double fake_time;
static double test_clock(void) { return fake_time += 1e-3; }

static fish *fresh(void) {
    fish *ctl = NULL;
    tsov_status s = tsov_robotic_fish_default_init(memory, sizeof memory, &ctl);
    if (s != TSOV_OK || ctl == NULL) {
        printf("FAIL cannot build a controller: %s\n", tsov_status_name(s));
        ++failed;
    }
    return ctl;
}

static void memory_and_handles(void) {
    fish *ctl = NULL;
    size_t size = tsov_robotic_fish_default_size();
    size_t align = tsov_robotic_fish_default_align();
    expect("header matches library", tsov_robotic_fish_default_check_header(), TSOV_OK);
    expect("check_abi: another settings size",
           tsov_robotic_fish_default_check_abi(TSOV_ABI_VERSION, sizeof(tsov_settings) + 8,
                                               sizeof(tsov_step_info)),
           TSOV_ERR_ABI_MISMATCH);
    expect("check_abi: another ABI version",
           tsov_robotic_fish_default_check_abi(TSOV_ABI_VERSION + 1, sizeof(tsov_settings),
                                               sizeof(tsov_step_info)),
           TSOV_ERR_ABI_MISMATCH);
    expect_true("size within MAX_SIZE", size > 0 && size <= TSOV_ROBOTIC_FISH_DEFAULT_MAX_SIZE);
    expect_true("align is a power of two <= ALIGN",
                align >= 8 && align <= TSOV_ROBOTIC_FISH_DEFAULT_ALIGN && (align & (align - 1)) == 0);
    expect("init: NULL memory", tsov_robotic_fish_default_init(NULL, size, &ctl), TSOV_ERR_NULL_POINTER);
    expect("init: misaligned memory", tsov_robotic_fish_default_init(memory + 1, size, &ctl),
           TSOV_ERR_MISALIGNED);
    expect("init: one byte short", tsov_robotic_fish_default_init(memory, size - 1, &ctl),
           TSOV_ERR_BUFFER_TOO_SMALL);
    expect("init: handle pointer inside the memory",
           tsov_robotic_fish_default_init(memory, size, (fish **)(void *)(memory + 64)),
           TSOV_ERR_OVERLAP);
    expect("init: misaligned handle pointer",
           tsov_robotic_fish_default_init(memory, size, (fish **)(void *)((unsigned char *)&ctl + 1)),
           TSOV_ERR_MISALIGNED);

    double x[NX] = {0}, u[NU];
    memset(memory, 0, sizeof memory);
    expect("step: zeroed memory (never initialised)",
           tsov_robotic_fish_default_step((fish *)(void *)memory, x, u, NULL), TSOV_ERR_NOT_INITIALIZED);
    expect("step: NULL handle", tsov_robotic_fish_default_step(NULL, x, u, NULL), TSOV_ERR_NULL_POINTER);
    expect("step: misaligned handle",
           tsov_robotic_fish_default_step((fish *)(void *)(memory + 4), x, u, NULL), TSOV_ERR_MISALIGNED);
    expect("init: exact size, NULL handle pointer", tsov_robotic_fish_default_init(memory, size, NULL),
           TSOV_OK);
    ctl = (fish *)(void *)memory;
    expect("step: the memory itself is the handle", tsov_robotic_fish_default_step(ctl, x, u, NULL), TSOV_OK);
    expect("deinit", tsov_robotic_fish_default_deinit(ctl), TSOV_OK);
    expect("step after deinit", tsov_robotic_fish_default_step(ctl, x, u, NULL), TSOV_ERR_NOT_INITIALIZED);
    ctl = fresh();
    memset(memory, 0xA5, 8);
    expect("step: overwritten mark", tsov_robotic_fish_default_step(ctl, x, u, NULL),
           TSOV_ERR_NOT_INITIALIZED);
}

static void steps(void) {
    fish *ctl = fresh();
    double x[NX] = {0}, u[NU] = {-7.0, -7.0};
    _Alignas(8) unsigned char raw[(NX + 1) * sizeof(double)];
    tsov_step_info info;
    double *shifted = (double *)(void *)(raw + 1);
    expect("step: NULL state", tsov_robotic_fish_default_step(ctl, NULL, u, &info), TSOV_ERR_NULL_POINTER);
    expect("step: NULL input", tsov_robotic_fish_default_step(ctl, x, NULL, &info), TSOV_ERR_NULL_POINTER);
    expect("step: misaligned state", tsov_robotic_fish_default_step(ctl, shifted, u, &info),
           TSOV_ERR_MISALIGNED);
    expect("step: misaligned input", tsov_robotic_fish_default_step(ctl, x, shifted, &info),
           TSOV_ERR_MISALIGNED);
    expect("step: input inside the controller",
           tsov_robotic_fish_default_step(ctl, x, (double *)(void *)(memory + 256), &info), TSOV_ERR_OVERLAP);
    expect("step: info inside the controller",
           tsov_robotic_fish_default_step(ctl, x, u, (tsov_step_info *)(void *)(memory + 512)),
           TSOV_ERR_OVERLAP);
    x[TSOV_ROBOTIC_FISH_DEFAULT_STATE_PSI] = NAN;
    expect("step: NaN state", tsov_robotic_fish_default_step(ctl, x, u, &info), TSOV_ERR_NON_FINITE_STATE);
    expect_true("step: NaN state leaves u unwritten", u[0] == -7.0 && u[1] == -7.0);
    x[TSOV_ROBOTIC_FISH_DEFAULT_STATE_PSI] = 0.0;
    x[TSOV_ROBOTIC_FISH_DEFAULT_STATE_U] = INFINITY;
    expect("step: infinite state", tsov_robotic_fish_default_step(ctl, x, u, &info),
           TSOV_ERR_NON_FINITE_STATE);
    x[TSOV_ROBOTIC_FISH_DEFAULT_STATE_U] = 0.0;
    expect("step: finite state after the errors", tsov_robotic_fish_default_step(ctl, x, u, &info), TSOV_OK);
    const double lo[NU] = TSOV_ROBOTIC_FISH_DEFAULT_U_LO, hi[NU] = TSOV_ROBOTIC_FISH_DEFAULT_U_HI;
    expect_true("step: input within the bounds",
                u[0] >= lo[0] && u[0] <= hi[0] && u[1] >= lo[1] && u[1] <= hi[1]);
    expect_true("step: info filled", info.solve_status == TSOV_SOLVE_SOLVED && info.iterations > 0 &&
                                         info.linearizations > 0 && isnan(info.solve_time));
    double xu[NX] = {0};
    expect("step: state and input in one array", tsov_robotic_fish_default_step(ctl, xu, xu, NULL), TSOV_OK);
    double big[(N + 1) * NX];
    expect("predicted_states: one double short",
           tsov_robotic_fish_default_predicted_states(ctl, big, (N + 1) * NX - 1), TSOV_ERR_BUFFER_TOO_SMALL);
    expect("predicted_states", tsov_robotic_fish_default_predicted_states(ctl, big, (N + 1) * NX), TSOV_OK);
    expect_true("predicted_states: x_0 is the measured state", big[0] == 0.0 && big[NX - 1] == 0.0);
    double w[NW];
    expect("controls: short buffer", tsov_robotic_fish_default_controls(ctl, w, NW - 1), TSOV_ERR_BUFFER_TOO_SMALL);
    expect("controls", tsov_robotic_fish_default_controls(ctl, w, NW), TSOV_OK);
    expect("reset", tsov_robotic_fish_default_reset(ctl), TSOV_OK);
    expect("reset: NULL", tsov_robotic_fish_default_reset(NULL), TSOV_ERR_NULL_POINTER);
}

static void params_modes_controllers(void) {
    fish *ctl = fresh();
    double t[2] = {1.0, -2.0}, p[NP];
    expect("set_target: one value", tsov_robotic_fish_default_set_target(ctl, t, 1), TSOV_ERR_LENGTH);
    expect("set_target: NULL", tsov_robotic_fish_default_set_target(ctl, NULL, 2), TSOV_ERR_NULL_POINTER);
    t[1] = NAN;
    expect("set_target: NaN", tsov_robotic_fish_default_set_target(ctl, t, 2), TSOV_ERR_NON_FINITE_VALUE);
    t[1] = -2.0;
    expect("set_target", tsov_robotic_fish_default_set_target(ctl, t, 2), TSOV_OK);
    expect("get_params: short buffer", tsov_robotic_fish_default_get_params(ctl, p, NP - 1),
           TSOV_ERR_BUFFER_TOO_SMALL);
    expect("get_params: NULL", tsov_robotic_fish_default_get_params(ctl, NULL, NP), TSOV_ERR_NULL_POINTER);
    expect("get_params", tsov_robotic_fish_default_get_params(ctl, p, NP), TSOV_OK);
    expect_true("the target is in the parameters",
                p[TSOV_ROBOTIC_FISH_DEFAULT_PARAM_X_T] == 1.0 && p[TSOV_ROBOTIC_FISH_DEFAULT_PARAM_Y_T] == -2.0);
    expect("set_param: past the end", tsov_robotic_fish_default_set_param(ctl, NP, 1.0), TSOV_ERR_UNKNOWN_PARAM);
    expect("set_param: infinite", tsov_robotic_fish_default_set_param(ctl, 0, -INFINITY),
           TSOV_ERR_NON_FINITE_VALUE);
    expect("set_param", tsov_robotic_fish_default_set_param(ctl, TSOV_ROBOTIC_FISH_DEFAULT_PARAM_TAU, 9.0),
           TSOV_OK);
    uint32_t mode = 99;
    expect("set_mode: past the end", tsov_robotic_fish_default_set_mode(ctl, TSOV_ROBOTIC_FISH_DEFAULT_NMODES),
           TSOV_ERR_UNKNOWN_MODE);
    expect("set_mode", tsov_robotic_fish_default_set_mode(ctl, TSOV_ROBOTIC_FISH_DEFAULT_MODE_STAGE2), TSOV_OK);
    expect("get_mode", tsov_robotic_fish_default_get_mode(ctl, &mode), TSOV_OK);
    expect_true("get_mode: the mode set", mode == TSOV_ROBOTIC_FISH_DEFAULT_MODE_STAGE2);
    expect("get_mode: NULL", tsov_robotic_fish_default_get_mode(ctl, NULL), TSOV_ERR_NULL_POINTER);
    expect("select_controller: past the end",
           tsov_robotic_fish_default_select_controller(ctl, TSOV_ROBOTIC_FISH_DEFAULT_NCONTROLLERS),
           TSOV_ERR_UNKNOWN_CONTROLLER);
    expect("select_controller: tsov_pose",
           tsov_robotic_fish_default_select_controller(ctl, TSOV_ROBOTIC_FISH_DEFAULT_CONTROLLER_TSOV_POSE),
           TSOV_OK);
    expect("get_params after select_controller", tsov_robotic_fish_default_get_params(ctl, p, NP), TSOV_OK);
    expect_true("select_controller keeps the parameters", p[TSOV_ROBOTIC_FISH_DEFAULT_PARAM_TAU] == 9.0 &&
                                                             p[TSOV_ROBOTIC_FISH_DEFAULT_PARAM_Y_T] == -2.0);
    expect_true("state names", strcmp(tsov_robotic_fish_default_state_name(TSOV_ROBOTIC_FISH_DEFAULT_STATE_PSI), "psi") == 0 &&
                                   tsov_robotic_fish_default_state_name(NX) == NULL);
}

/* Field by field: the struct's padding bytes are unspecified. */
static int same_settings(const tsov_settings *a, const tsov_settings *b) {
    return a->tol_step == b->tol_step &&
           a->tol_stat == b->tol_stat &&
           a->tol_floor_step == b->tol_floor_step &&
           a->tol_ineq == b->tol_ineq &&
           a->tol_qp == b->tol_qp &&
           a->ls_armijo == b->ls_armijo &&
           a->ls_backtrack == b->ls_backtrack &&
           a->tol_min_step == b->tol_min_step &&
           a->reg_min == b->reg_min &&
           a->reg_max == b->reg_max &&
           a->tol_newton_local == b->tol_newton_local &&
           a->tol_newton_switch == b->tol_newton_switch &&
           a->newton_reuse_ratio == b->newton_reuse_ratio &&
           a->tol_newton_reuse == b->tol_newton_reuse &&
           a->max_time == b->max_time &&
           a->max_iter == b->max_iter &&
           a->max_iter_qp == b->max_iter_qp &&
           a->max_iter_ls == b->max_iter_ls &&
           a->newton_enable == b->newton_enable &&
           a->newton_exact == b->newton_exact &&
           a->newton_warm_start == b->newton_warm_start &&
           a->newton_warm_reuse == b->newton_warm_reuse &&
           a->newton_reuse == b->newton_reuse &&
           a->warm_start == b->warm_start &&
           a->rti == b->rti;
}

static void settings_case(fish *ctl, const char *what, tsov_settings s, tsov_status want, const char *field) {
    const char *got_field = NULL;
    tsov_settings before, after;
    tsov_robotic_fish_default_get_settings(ctl, &before);
    expect(what, tsov_robotic_fish_default_set_settings(ctl, &s), want);
    tsov_status c = tsov_robotic_fish_default_check_settings(&s, &got_field);
    expect_true("  check_settings agrees and names the field",
                c == want && (field == NULL || (got_field != NULL && strcmp(got_field, field) == 0)));
    tsov_robotic_fish_default_get_settings(ctl, &after);
    if (want != TSOV_OK) {
        expect_true("  and the controller's settings are unchanged", same_settings(&before, &after));
    }
}

static void settings(void) {
    fish *ctl = fresh();
    tsov_settings d, s;
    expect("default_settings: NULL", tsov_robotic_fish_default_default_settings(NULL), TSOV_ERR_NULL_POINTER);
    expect("default_settings", tsov_robotic_fish_default_default_settings(&d), TSOV_OK);
    expect_true("defaults", d.max_iter == 100 && d.tol_step == 1e-10 && d.warm_start && !d.rti &&
                                isinf(d.max_time));
    expect("set_settings: NULL", tsov_robotic_fish_default_set_settings(ctl, NULL), TSOV_ERR_NULL_POINTER);
    s = d; s.max_iter = 0;
    settings_case(ctl, "max_iter = 0", s, TSOV_ERR_SETTING_ITERATION_LIMIT, "max_iter");
    s = d; s.tol_step = -1.0;
    settings_case(ctl, "tol_step = -1", s, TSOV_ERR_SETTING_TOLERANCE, "tol_step");
    s = d; s.tol_stat = NAN;
    settings_case(ctl, "tol_stat = NaN", s, TSOV_ERR_SETTING_TOLERANCE, "tol_stat");
    s = d; s.ls_armijo = 0.7;
    settings_case(ctl, "ls_armijo = 0.7", s, TSOV_ERR_SETTING_LINE_SEARCH, "ls_armijo");
    s = d; s.reg_min = 2.0; s.reg_max = 1.0;
    settings_case(ctl, "reg_min > reg_max", s, TSOV_ERR_SETTING_REGULARISATION, "reg_min");
    s = d; s.max_time = 0.0;
    settings_case(ctl, "max_time = 0", s, TSOV_ERR_SETTING_TIME_BUDGET, "max_time");
    s = d; s.max_time = 0.5;
    settings_case(ctl, "max_time = 0.5 without a clock", s, TSOV_ERR_SETTING_NO_CLOCK, "max_time");
    s = d;
    memset(&s.rti, 2, 1);
    settings_case(ctl, "rti holds the byte 2", s, TSOV_ERR_SETTING_FLAG, "rti");
    expect("set_clock", tsov_robotic_fish_default_set_clock(test_clock), TSOV_OK);
    s = d; s.max_time = 0.5; s.tol_step = 1e-6;
    settings_case(ctl, "max_time = 0.5 with a clock", s, TSOV_OK, NULL);
    tsov_settings got;
    expect("get_settings", tsov_robotic_fish_default_get_settings(ctl, &got), TSOV_OK);
    expect_true("get_settings returns what was set", got.max_time == 0.5 && got.tol_step == 1e-6);
    double x[NX] = {0}, u[NU];
    tsov_step_info info;
    expect("step with a clock", tsov_robotic_fish_default_step(ctl, x, u, &info), TSOV_OK);
    expect_true("step with a clock: solve_time from it", info.solve_time > 0.0 && !isnan(info.solve_time));
    expect("set_clock: NULL clears it", tsov_robotic_fish_default_set_clock(NULL), TSOV_OK);
}

static void model_functions(void) {
    const double p[NP] = TSOV_ROBOTIC_FISH_DEFAULT_DEFAULT_PARAMS;
    double x[NX] = {0}, u[NU] = {0.5, 0.0}, xdot[NX], y[NY];
    expect("dynamics: NULL state", tsov_robotic_fish_default_dynamics(NULL, u, p, xdot), TSOV_ERR_NULL_POINTER);
    expect("dynamics: NULL params", tsov_robotic_fish_default_dynamics(x, u, NULL, xdot), TSOV_ERR_NULL_POINTER);
    expect("dynamics: NULL output", tsov_robotic_fish_default_dynamics(x, u, p, NULL), TSOV_ERR_NULL_POINTER);
    expect("dynamics", tsov_robotic_fish_default_dynamics(x, u, p, xdot), TSOV_OK);
    expect_true("dynamics: thrust accelerates", xdot[TSOV_ROBOTIC_FISH_DEFAULT_STATE_U] > 0.0);
    expect("outputs", tsov_robotic_fish_default_outputs(x, p, y), TSOV_OK);
    expect_true("outputs: distance to the default target",
                fabs(y[TSOV_ROBOTIC_FISH_DEFAULT_OUTPUT_R_E] - p[TSOV_ROBOTIC_FISH_DEFAULT_PARAM_X_T]) < 1e-3);
    expect_true("status names and messages",
                strcmp(tsov_status_name(TSOV_ERR_OVERLAP), "TSOV_ERR_OVERLAP") == 0 &&
                    strcmp(tsov_status_name(-1), "TSOV_UNKNOWN_STATUS") == 0 &&
                    strlen(tsov_status_message(TSOV_ERR_NON_FINITE_STATE)) > 10);
}

int main(void) {
    memory_and_handles();
    steps();
    params_modes_controllers();
    settings();
    model_functions();
    printf("%d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
