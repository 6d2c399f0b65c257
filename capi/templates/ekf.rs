
    // ---- The extended Kalman filter (the spec's `measure` items) ----

    use tsov_runtime::EstimatorError;

    /// Number of measurements.
    const NM: usize = model::NM;
    /// The initialisation mark of an estimator's memory (the controller's mark, flipped, so
    /// that neither handle passes for the other).
    const EKF_MAGIC: u64 = !MAGIC;

    const _: () = {
        assert!(
            NM == {{ nm }},
            "the C layer was generated for another number of measurements than its model module"
        );
        assert!(
            align_of::<EkfSlot>() <= 16,
            "{{ upper }}_ALIGN (16) is too small for the estimator"
        );
    };

    type Estimator = model::Estimator;

    /// What the embedder's memory holds after `_ekf_init`: the mark, then the estimator.
    #[repr(C)]
    struct EkfSlot {
        magic: u64,
        estimator: Estimator,
    }

    /// The opaque C type `{{ prefix }}_ekf`: a pointer to it is a pointer to an [`EkfSlot`].
    #[repr(C)]
    pub struct EkfHandle {
        _opaque: [u8; 0],
        _marker: core::marker::PhantomData<(*mut u8, core::marker::PhantomPinned)>,
    }

    /// `tsov_ekf_info` of `tsov.h`.
    #[repr(C)]
    pub struct EkfInfo {
        /// The normalised innovation squared of the measurement.
        pub nis: f64,
        /// The gate it was compared with.
        pub gate: f64,
    }

    /// The estimator behind `ekf`, for writing: non-NULL, aligned, marked.
    ///
    /// # Safety
    /// `ekf` is NULL or points to at least `size_of::<EkfSlot>()` bytes that nothing else
    /// reads or writes during the call.
    unsafe fn estimator_mut<'a>(ekf: *mut EkfHandle) -> Result<&'a mut Estimator, i32> {
        let slot = ekf.cast::<EkfSlot>();
        if slot.is_null() {
            return Err(status::ERR_NULL_POINTER);
        }
        if !slot.is_aligned() {
            return Err(status::ERR_MISALIGNED);
        }
        // SAFETY: non-NULL and aligned (checked), readable (caller); the mark is the first
        // field of the `repr(C)` slot, and every bit pattern is a `u64`.
        let magic = unsafe { slot.cast::<u64>().read() };
        if magic != EKF_MAGIC {
            return Err(status::ERR_NOT_INITIALIZED);
        }
        // SAFETY: `_ekf_init` wrote a whole `EkfSlot` there (the mark says so), the pointer
        // is aligned, and nothing else accesses the memory during the call (caller).
        Ok(unsafe { &mut (*slot).estimator })
    }

    /// Checks an output of `count` doubles at `p` against the estimator's memory.
    fn check_ekf_out<T>(p: *mut T, count: usize, ekf: *const EkfHandle) -> Result<(), i32> {
        if p.is_null() {
            return Err(status::ERR_NULL_POINTER);
        }
        if !p.is_aligned() {
            return Err(status::ERR_MISALIGNED);
        }
        let start = p.addr();
        let end = start.saturating_add(count.saturating_mul(size_of::<T>()));
        let s_start = ekf.addr();
        let s_end = s_start.saturating_add(size_of::<EkfSlot>());
        if start < s_end && s_start < end {
            return Err(status::ERR_OVERLAP);
        }
        Ok(())
    }

    fn estimator_code(e: EstimatorError) -> i32 {
        match e {
            EstimatorError::NonFinite { .. } => status::ERR_NON_FINITE_VALUE,
            EstimatorError::Outlier { .. } => status::ERR_MEASUREMENT_REJECTED,
            EstimatorError::SingularInnovation => status::ERR_ESTIMATOR_SINGULAR,
            EstimatorError::Diverged => status::ERR_ESTIMATOR_DIVERGED,
            EstimatorError::BadSetting => status::ERR_ESTIMATOR_SETTING,
        }
    }

    fn result_code(r: Result<(), EstimatorError>) -> i32 {
        match r {
            Ok(()) => status::OK,
            Err(e) => estimator_code(e),
        }
    }

    /// Bytes of memory an estimator takes.
    #[unsafe(no_mangle)]
    pub extern "C" fn {{ prefix }}_ekf_size() -> usize {
        size_of::<EkfSlot>()
    }

    /// Alignment the estimator memory needs.
    #[unsafe(no_mangle)]
    pub extern "C" fn {{ prefix }}_ekf_align() -> usize {
        align_of::<EkfSlot>()
    }

    /// Builds an estimator in `mem` and stores the handle in `*ekf` (when not NULL).
    ///
    /// # Safety
    /// `mem` is NULL or points to `len` writable bytes that nothing else uses while the
    /// estimator lives; `ekf` is NULL or points to a writable pointer.
    #[unsafe(no_mangle)]
    pub unsafe extern "C" fn {{ prefix }}_ekf_init(
        mem: *mut c_void,
        len: usize,
        ekf: *mut *mut EkfHandle,
    ) -> i32 {
        let slot = mem.cast::<EkfSlot>();
        if slot.is_null() {
            return status::ERR_NULL_POINTER;
        }
        if !slot.is_aligned() {
            return status::ERR_MISALIGNED;
        }
        if len < size_of::<EkfSlot>() {
            return status::ERR_BUFFER_TOO_SMALL;
        }
        if let (false, Err(code)) = (ekf.is_null(), check_ekf_out(ekf, 1, slot.cast())) {
            return code;
        }
        // SAFETY: `slot` is non-NULL, aligned and has `size_of::<EkfSlot>()` writable bytes
        // (checked length, caller); writing a whole `EkfSlot` initialises them, and the old
        // content is neither read nor dropped.
        unsafe {
            slot.write(EkfSlot {
                magic: EKF_MAGIC,
                estimator: Estimator::new(),
            })
        };
        if !ekf.is_null() {
            // SAFETY: non-NULL, aligned and outside the estimator (checked), writable (caller).
            unsafe { ekf.write(slot.cast::<EkfHandle>()) };
        }
        status::OK
    }

    /// Back to the state `_ekf_init` leaves: `x = 0`, `P = I`, the default parameters.
    ///
    /// # Safety
    /// `ekf` is NULL or a handle from `_ekf_init` whose memory nothing else accesses during
    /// the call.
    #[unsafe(no_mangle)]
    pub unsafe extern "C" fn {{ prefix }}_ekf_reset(ekf: *mut EkfHandle) -> i32 {
        // SAFETY: the caller's contract on `ekf`.
        let e = match unsafe { estimator_mut(ekf) } {
            Ok(e) => e,
            Err(code) => return code,
        };
        *e = Estimator::new();
        status::OK
    }

    /// Sets the estimate to `x0` (NX doubles) with the diagonal covariance of the standard
    /// deviations `std0` (NX doubles).
    ///
    /// # Safety
    /// As [`{{ prefix }}_ekf_reset`] for `ekf`; `x0` and `std0` are NULL or point to NX
    /// readable doubles.
    #[unsafe(no_mangle)]
    pub unsafe extern "C" fn {{ prefix }}_ekf_set_state_diag(
        ekf: *mut EkfHandle,
        x0: *const f64,
        std0: *const f64,
    ) -> i32 {
        // SAFETY: the caller's contract on `ekf`.
        let e = match unsafe { estimator_mut(ekf) } {
            Ok(e) => e,
            Err(code) => return code,
        };
        // SAFETY: the caller's contract on `x0` and `std0`.
        let (x0, std0) = match unsafe { (read::<NX>(x0), read::<NX>(std0)) } {
            (Ok(x), Ok(s)) => (x, s),
            (Err(code), _) | (_, Err(code)) => return code,
        };
        result_code(e.set_state_diag(&x0, &std0))
    }

    /// Sets parameter `index` of the estimator's model to `value`.
    ///
    /// # Safety
    /// As [`{{ prefix }}_ekf_reset`].
    #[unsafe(no_mangle)]
    pub unsafe extern "C" fn {{ prefix }}_ekf_set_param(
        ekf: *mut EkfHandle,
        index: u32,
        value: f64,
    ) -> i32 {
        // SAFETY: the caller's contract on `ekf`.
        let e = match unsafe { estimator_mut(ekf) } {
            Ok(e) => e,
            Err(code) => return code,
        };
        let mut p = *e.params();
        let Some(slot) = usize::try_from(index).ok().and_then(|i| p.get_mut(i)) else {
            return status::ERR_UNKNOWN_PARAM;
        };
        if !value.is_finite() {
            return status::ERR_NON_FINITE_VALUE;
        }
        *slot = value;
        result_code(e.set_params(&p))
    }

    /// Sets the chi-square gate on the normalised innovation squared (`INFINITY` accepts
    /// every finite measurement).
    ///
    /// # Safety
    /// As [`{{ prefix }}_ekf_reset`].
    #[unsafe(no_mangle)]
    pub unsafe extern "C" fn {{ prefix }}_ekf_set_gate(ekf: *mut EkfHandle, gate: f64) -> i32 {
        // SAFETY: the caller's contract on `ekf`.
        let e = match unsafe { estimator_mut(ekf) } {
            Ok(e) => e,
            Err(code) => return code,
        };
        result_code(e.set_gate(gate))
    }

    /// The time update over one period with the input `u` (NU doubles) held.
    ///
    /// # Safety
    /// As [`{{ prefix }}_ekf_reset`] for `ekf`; `u` is NULL or points to NU readable doubles.
    #[unsafe(no_mangle)]
    pub unsafe extern "C" fn {{ prefix }}_ekf_predict(ekf: *mut EkfHandle, u: *const f64) -> i32 {
        // SAFETY: the caller's contract on `ekf`.
        let e = match unsafe { estimator_mut(ekf) } {
            Ok(e) => e,
            Err(code) => return code,
        };
        // SAFETY: the caller's contract on `u`.
        let u = match unsafe { read::<NU>(u) } {
            Ok(u) => u,
            Err(code) => return code,
        };
        result_code(e.predict(&u))
    }

    /// The measurement update with `z` (NM doubles); `info` (when not NULL) receives the
    /// normalised innovation squared and the gate, also when the gate rejects `z`.
    ///
    /// # Safety
    /// As [`{{ prefix }}_ekf_reset`] for `ekf`; `z` is NULL or points to NM readable doubles;
    /// `info` is NULL or points to a writable `tsov_ekf_info`.
    #[unsafe(no_mangle)]
    pub unsafe extern "C" fn {{ prefix }}_ekf_update(
        ekf: *mut EkfHandle,
        z: *const f64,
        info: *mut EkfInfo,
    ) -> i32 {
        // SAFETY: the caller's contract on `ekf`.
        let e = match unsafe { estimator_mut(ekf) } {
            Ok(e) => e,
            Err(code) => return code,
        };
        // SAFETY: the caller's contract on `z`.
        let z = match unsafe { read::<NM>(z) } {
            Ok(z) => z,
            Err(code) => return code,
        };
        if let (false, Err(code)) = (info.is_null(), check_ekf_out(info, 1, ekf)) {
            return code;
        }
        let (code, seen) = match e.update(&z) {
            Ok(u) => (status::OK, Some((u.nis, e.gate()))),
            Err(EstimatorError::Outlier { nis, gate }) => {
                (status::ERR_MEASUREMENT_REJECTED, Some((nis, gate)))
            }
            Err(err) => (estimator_code(err), None),
        };
        if let (Some((nis, gate)), false) = (seen, info.is_null()) {
            // SAFETY: non-NULL, aligned and outside the estimator (checked), writable (caller).
            unsafe { info.write(EkfInfo { nis, gate }) };
        }
        code
    }

    /// Copies the state estimate (NX doubles) to `x`.
    ///
    /// # Safety
    /// As [`{{ prefix }}_ekf_reset`] for `ekf`; `x` is NULL or points to NX writable doubles.
    #[unsafe(no_mangle)]
    pub unsafe extern "C" fn {{ prefix }}_ekf_state(ekf: *mut EkfHandle, x: *mut f64) -> i32 {
        // SAFETY: the caller's contract on `ekf`.
        let e = match unsafe { estimator_mut(ekf) } {
            Ok(e) => e,
            Err(code) => return code,
        };
        if let Err(code) = check_ekf_out(x, NX, ekf) {
            return code;
        }
        // SAFETY: checked above; NX writable doubles (caller).
        unsafe { write::<NX>(x, e.state()) };
        status::OK
    }

    /// Copies the covariance of the estimate (NX × NX doubles, row-major) to `p`.
    ///
    /// # Safety
    /// As [`{{ prefix }}_ekf_reset`] for `ekf`; `p` is NULL or points to NX * NX writable
    /// doubles.
    #[unsafe(no_mangle)]
    pub unsafe extern "C" fn {{ prefix }}_ekf_covariance(ekf: *mut EkfHandle, p: *mut f64) -> i32 {
        // SAFETY: the caller's contract on `ekf`.
        let e = match unsafe { estimator_mut(ekf) } {
            Ok(e) => e,
            Err(code) => return code,
        };
        if let Err(code) = check_ekf_out(p, NX * NX, ekf) {
            return code;
        }
        // SAFETY: checked above; NX * NX writable doubles (caller), and `[[f64; NX]; NX]` has
        // the layout of NX * NX consecutive doubles.
        unsafe { p.cast::<[[f64; NX]; NX]>().write(*e.covariance()) };
        status::OK
    }
