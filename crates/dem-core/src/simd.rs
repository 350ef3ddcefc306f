//! Wider vector instructions for the hot loops, chosen at run time.
//!
//! The portable build may use only SSE2 on x86-64. The loops that vectorise
//! (capillary exponentials, contact-law lanes, kicks) run faster with AVX2 or
//! AVX-512, so [`vectorized!`](crate::vectorized) compiles an expression once
//! more for each wider tier and picks one by the CPU. No tier enables FMA, and
//! Rust never contracts a multiply and an add by itself, so every tier rounds
//! every operation exactly as the portable code does: the results are the
//! same bits on every machine (test `tests/simd_tiers.rs`).

use std::sync::atomic::{AtomicU8, Ordering};

/// An instruction-set tier for the vectorised loops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Tier {
    /// What the build targets (SSE2 on x86-64).
    Portable,
    /// AVX and AVX2 (256-bit vectors).
    Avx2,
    /// AVX-512 F, VL, DQ and BW (512-bit vectors and masks).
    Avx512,
}

impl Tier {
    /// Every tier, narrowest first.
    pub const ALL: [Tier; 3] = [Tier::Portable, Tier::Avx2, Tier::Avx512];

    /// Name used by `SOOT_SIMD` and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Tier::Portable => "portable",
            Tier::Avx2 => "avx2",
            Tier::Avx512 => "avx512",
        }
    }

    /// The tier named `s` (as [`Tier::name`] spells it).
    pub fn parse(s: &str) -> Option<Tier> {
        Tier::ALL.into_iter().find(|t| t.name() == s)
    }

    /// Whether this CPU can run the tier.
    pub fn supported(self) -> bool {
        match self {
            Tier::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Tier::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Tier::Avx512 => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512vl")
                    && std::arch::is_x86_feature_detected!("avx512dq")
                    && std::arch::is_x86_feature_detected!("avx512bw")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The widest tier this CPU runs.
    pub fn best() -> Tier {
        Tier::ALL
            .into_iter()
            .rev()
            .find(|t| t.supported())
            .unwrap_or(Tier::Portable)
    }
}

const UNSET: u8 = u8::MAX;
static TIER: AtomicU8 = AtomicU8::new(UNSET);

fn from_u8(v: u8) -> Tier {
    Tier::ALL[v as usize]
}

/// What the environment variable `SOOT_SIMD` asks for: `None` when it is
/// unset, `Some(Err(value))` when it names no tier (for front ends to report).
pub fn requested() -> Option<Result<Tier, String>> {
    let v = std::env::var("SOOT_SIMD").ok()?;
    Some(Tier::parse(v.trim()).ok_or(v))
}

/// The tier the loops use: the widest the CPU runs, lowered by the
/// environment variable `SOOT_SIMD` (`portable`, `avx2` or `avx512`) when
/// that names a narrower one, or by [`set_tier`]. Unknown names are ignored
/// ([`requested`] reports them).
#[inline]
pub fn tier() -> Tier {
    let v = TIER.load(Ordering::Relaxed);
    if v != UNSET {
        return from_u8(v);
    }
    let best = Tier::best();
    let t = match requested() {
        Some(Ok(asked)) => asked.min(best),
        _ => best,
    };
    TIER.store(t as u8, Ordering::Relaxed);
    t
}

/// Use `t` from now on, in every thread (for comparisons and benchmarks).
/// Refused, leaving the tier as it was, when the CPU cannot run `t`.
pub fn set_tier(t: Tier) -> Result<(), Tier> {
    if !t.supported() {
        return Err(t);
    }
    TIER.store(t as u8, Ordering::Relaxed);
    Ok(())
}

/// Runs `f` compiled with AVX-512 enabled (through inlining).
///
/// # Safety
/// The CPU must support [`Tier::Avx512`].
#[doc(hidden)]
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx,avx2,avx512f,avx512vl,avx512dq,avx512bw")]
pub unsafe fn run_avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// Runs `f` compiled with AVX2 enabled (through inlining).
///
/// # Safety
/// The CPU must support [`Tier::Avx2`].
#[doc(hidden)]
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx,avx2")]
pub unsafe fn run_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// Evaluate an expression with the vector instructions of [`tier()`].
///
/// Each tier gets its own closure, called once, so LLVM inlines the
/// expression into a function compiled for that tier. Make the expression a
/// call of an `#[inline(always)]` function that takes its inputs as
/// arguments, slices included: captured references would be reloaded in
/// every iteration (LLVM cannot tell they do not alias the outputs), and the
/// loop would stay scalar. Code it calls that is not inlined runs portable.
/// Put only loops here whose arithmetic is plain IEEE operations (square
/// roots included) or the crate's own functions (no libm): those give the
/// same bits on every tier.
#[macro_export]
macro_rules! vectorized {
    ($e:expr) => {{
        #[cfg(target_arch = "x86_64")]
        {
            match $crate::simd::tier() {
                $crate::simd::Tier::Avx512 => {
                    let f = || $e;
                    // SAFETY: tier() returns only tiers the CPU supports.
                    unsafe { $crate::simd::run_avx512(f) }
                }
                $crate::simd::Tier::Avx2 => {
                    let f = || $e;
                    // SAFETY: as above.
                    unsafe { $crate::simd::run_avx2(f) }
                }
                $crate::simd::Tier::Portable => $e,
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            $e
        }
    }};
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_best_is_supported() {
        for t in Tier::ALL {
            assert_eq!(Tier::parse(t.name()), Some(t));
        }
        assert_eq!(Tier::parse("sse9"), None);
        assert!(Tier::best().supported());
        assert!(Tier::Portable.supported());
        assert!(tier().supported());
    }

    #[test]
    fn only_supported_tiers_can_be_set() {
        for t in Tier::ALL {
            if !t.supported() {
                assert_eq!(set_tier(t), Err(t));
            }
        }
        // Setting the current tier changes nothing for the other tests.
        assert_eq!(set_tier(tier()), Ok(()));
    }
}
