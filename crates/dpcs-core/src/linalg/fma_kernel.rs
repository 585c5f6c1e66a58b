//! Shared pieces of the hand-unrolled band kernels ([`crate::linalg::band`], [`crate::linalg::split_band`]):
//! the slot-unrolling macro and the fused or separate multiply-add they are generic over.

/// Expands `$row!(base, T)` for the slots `T = 0, 1, …, 15` (ascending) or `15, …, 0`
/// (descending); each row macro skips `T ≥ W` (the caller's const generic), so after
/// monomorphisation a block of `W` rows is unrolled with constant slot indices (LLVM does not
/// fully unroll blocks this large itself).
macro_rules! each_slot {
    ($row:ident, $base:expr) => {
        each_slot!(@ $row, $base; 0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15)
    };
    (rev $row:ident, $base:expr) => {
        each_slot!(@ $row, $base; 15 14 13 12 11 10 9 8 7 6 5 4 3 2 1 0)
    };
    (@ $row:ident, $base:expr; $($t:literal)*) => {
        $( if $t < W { $row!($base + $t, $t); } )*
    };
}
pub(crate) use each_slot;

/// `a · b + c`, fused or not.
pub(crate) trait MulAdd {
    fn mul_add(a: f64, b: f64, c: f64) -> f64;
}

/// One rounding: `f64::mul_add` (an FMA instruction where the CPU has one and it is enabled).
pub(crate) struct Fused;

impl MulAdd for Fused {
    #[inline(always)]
    fn mul_add(a: f64, b: f64, c: f64) -> f64 {
        a.mul_add(b, c)
    }
}

/// Two roundings; for x86-64 CPUs without FMA, where `f64::mul_add` would be a library call.
#[cfg(target_arch = "x86_64")]
pub(crate) struct Separate;

#[cfg(target_arch = "x86_64")]
impl MulAdd for Separate {
    #[inline(always)]
    fn mul_add(a: f64, b: f64, c: f64) -> f64 {
        a * b + c
    }
}
