
/* ---- The extended Kalman filter of the spec's `measure` items ----
 *
 *     static _Alignas(M_ALIGN) unsigned char emem[SIZE];   SIZE >= P_ekf_size()
 *     P_ekf *ekf;
 *     P_ekf_init(emem, sizeof emem, &ekf);
 *     P_ekf_set_state_diag(ekf, x0, std0);
 *     for (;;) {
 *         read z;
 *         P_ekf_update(ekf, z, NULL);     TSOV_ERR_MEASUREMENT_REJECTED: outlier, skipped
 *         P_ekf_state(ekf, x);
 *         P_step(ctl, x, u, NULL); apply u;
 *         P_ekf_predict(ekf, u);
 *     }
 *
 * Every estimator function leaves the estimate unchanged when it returns an error. */

/* Number of measurements z (_ekf_update takes this many values, in M_MEASUREMENT_* order). */
#define {{ upper }}_NM {{ nm }}

/* The estimator: opaque, it lives in the embedder's memory. */
typedef struct {{ prefix }}_ekf {{ prefix }}_ekf;

/* Bytes of memory an estimator takes (on the target the library was built for). */
size_t {{ prefix }}_ekf_size(void);
/* Alignment the memory given to _ekf_init needs (<= {{ upper }}_ALIGN). */
size_t {{ prefix }}_ekf_align(void);

/* Builds an estimator in `mem` (`len` bytes, at least _ekf_size(), aligned to _ekf_align()):
 * x = 0, P = I, the default parameters, the spec's period and the default gate (the 99.9 %
 * chi-square quantile with NM degrees of freedom). `*ekf` (when not NULL) receives the handle.
 * Errors: TSOV_ERR_NULL_POINTER, TSOV_ERR_MISALIGNED, TSOV_ERR_BUFFER_TOO_SMALL. */
tsov_status {{ prefix }}_ekf_init(void *mem, size_t len, {{ prefix }}_ekf **ekf);

/* Back to the state _ekf_init leaves. */
tsov_status {{ prefix }}_ekf_reset({{ prefix }}_ekf *ekf);

/* Sets the estimate to `x0` (NX doubles) with the diagonal covariance diag(std0^2) (`std0`:
 * NX standard deviations).
 * Errors: TSOV_ERR_NON_FINITE_VALUE, the pointer checks. */
tsov_status {{ prefix }}_ekf_set_state_diag({{ prefix }}_ekf *ekf, const double *x0, const double *std0);

/* Sets parameter `index` (a {{ upper }}_PARAM_* value) of the estimator's model and noise
 * levels to the finite `value`.
 * Errors: TSOV_ERR_UNKNOWN_PARAM, TSOV_ERR_NON_FINITE_VALUE, TSOV_ERR_ESTIMATOR_SETTING (a
 * noise level would be negative or not finite). */
tsov_status {{ prefix }}_ekf_set_param({{ prefix }}_ekf *ekf, uint32_t index, double value);

/* Sets the chi-square gate on the normalised innovation squared (INFINITY: no gate).
 * Errors: TSOV_ERR_ESTIMATOR_SETTING (NaN, zero or negative). */
tsov_status {{ prefix }}_ekf_set_gate({{ prefix }}_ekf *ekf, double gate);

/* The time update over one period {{ upper }}_DT with the input `u` (NU doubles) held: the
 * controller's RK4 with sensitivities, P = A P A' + Q dt.
 * Errors: TSOV_ERR_NON_FINITE_VALUE, TSOV_ERR_ESTIMATOR_DIVERGED, the pointer checks. */
tsov_status {{ prefix }}_ekf_predict({{ prefix }}_ekf *ekf, const double *u);

/* The measurement update with `z` (NM doubles), Joseph form, angle innovations wrapped.
 * `info` may be NULL.
 * Errors: TSOV_ERR_NON_FINITE_VALUE (a NaN or infinite entry), TSOV_ERR_MEASUREMENT_REJECTED
 * (the gate; `info` is written), TSOV_ERR_ESTIMATOR_SINGULAR, TSOV_ERR_ESTIMATOR_DIVERGED,
 * the pointer checks. */
tsov_status {{ prefix }}_ekf_update({{ prefix }}_ekf *ekf, const double *z, tsov_ekf_info *info);

/* Copies the state estimate (NX doubles) to `x`. */
tsov_status {{ prefix }}_ekf_state({{ prefix }}_ekf *ekf, double *x);

/* Copies the covariance of the estimate (NX * NX doubles, row-major) to `p`. */
tsov_status {{ prefix }}_ekf_covariance({{ prefix }}_ekf *ekf, double *p);
