//! SPH smoothing kernels in 1, 2 and 3 dimensions.
//!
//! Every kernel is written as `W(r, h) = sigma_d / h^d * f(q)` with `q = r / h`, where `h` is the
//! **support radius** (compact kernels vanish for `q >= 1`). The Gaussian has no compact support;
//! there `h` is its width and it is truncated at `q = 3` ([`Kernel::SUPPORT`] = 3).
//!
//! Other codes use other conventions: Monaghan's and Phantom's `h` is half the support radius
//! (support `2h`), SWIFT's `H = gamma_K h`. To convert, pass `h = 2 h_monaghan` or `h = H_swift`.
//!
//! One file per kernel family; each implements [`Kernel`] with the formula and its source cited.

mod cubic_spline;
mod gaussian;
mod quintic;
mod top_hat;
mod wendland;

pub use cubic_spline::CubicSpline;
pub use gaussian::Gaussian;
pub use quintic::Quintic;
pub use top_hat::TopHat;
pub use wendland::{WendlandC2, WendlandC4, WendlandC6};

use crate::error::{Result, SphError};

/// A radial SPH kernel `W(r, h) = sigma_d h^-d f(r/h)`.
///
/// Implementors are zero-sized types so that loops generic over `K: Kernel` compile to straight
/// code; [`KernelKind`] picks one at run time.
pub trait Kernel: Copy + Default + Send + Sync + 'static {
    /// The kernel's name as the user spells it (e.g. `"cubic_spline"`).
    const NAME: &'static str;
    /// Support radius in units of `h`: `W = 0` for `r >= SUPPORT * h`.
    const SUPPORT: f64 = 1.0;
    /// Whether the kernel has a usable gradient (false for the top-hat, whose `dW/dr` is zero).
    const HAS_GRADIENT: bool = true;

    /// Normalisation constant `sigma_d` for dimension `dim` (1, 2 or 3).
    fn sigma(dim: usize) -> f64;
    /// Shape function `f(q)`; zero for `q >= SUPPORT`.
    fn f(q: f64, dim: usize) -> f64;
    /// Derivative `df/dq`; zero for `q >= SUPPORT`.
    fn df(q: f64, dim: usize) -> f64;

    /// `W(r, h)` in `D` dimensions.
    #[inline(always)]
    fn w<const D: usize>(r: f64, h: f64) -> f64 {
        // q = r / h by division, so that r = h gives exactly q = 1 (the top-hat's edge)
        let hinv = 1.0 / h;
        Self::sigma(D) * hinv.powi(D as i32) * Self::f(r / h, D)
    }

    /// Radial derivative `dW/dr (r, h)` in `D` dimensions.
    #[inline(always)]
    fn dw<const D: usize>(r: f64, h: f64) -> f64 {
        let hinv = 1.0 / h;
        Self::sigma(D) * hinv.powi(D as i32 + 1) * Self::df(r / h, D)
    }

    /// `dW/dh (r, h) = -h^-(d+1) sigma_d (d f(q) + q f'(q))`, needed for the grad-h terms.
    #[inline(always)]
    fn dw_dh<const D: usize>(r: f64, h: f64) -> f64 {
        let hinv = 1.0 / h;
        let q = r / h;
        -Self::sigma(D) * hinv.powi(D as i32 + 1) * (D as f64 * Self::f(q, D) + q * Self::df(q, D))
    }
}

/// A particle's `1/h` and `sigma_d h^-(d+1)`, the factors of its kernel gradient
/// ([`GradScale::dw`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GradScale {
    /// `1 / h`.
    pub hinv: f64,
    /// `sigma_d h^-(d+1)`.
    pub norm: f64,
}

impl GradScale {
    /// The factors of kernel `K` in `D` dimensions at support radius `h`.
    #[inline(always)]
    pub fn of<K: Kernel, const D: usize>(h: f64) -> Self {
        let hinv = 1.0 / h;
        GradScale { hinv, norm: K::sigma(D) * hinv.powi(D as i32 + 1) }
    }

    /// `dW/dr` at `r`, zero outside the support: [`Kernel::dw`] with its divisions done once
    /// per particle instead of once per pair (it may differ from `dw` in the last bit). The
    /// support is chosen, not branched on: wherever h varies, the branch is mispredicted.
    #[inline(always)]
    pub fn dw<K: Kernel, const D: usize>(self, r: f64) -> f64 {
        let q = r * self.hinv;
        let f = self.norm * K::df(q, D);
        if q < K::SUPPORT {
            f
        } else {
            0.0
        }
    }
}

/// Run-time choice of a kernel, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum KernelKind {
    /// Monaghan & Lattanzio (1985) M4 cubic spline.
    CubicSpline,
    /// Gaussian, truncated at 3 h and renormalised.
    Gaussian,
    /// Top-hat (uniform inside the support).
    TopHat,
    /// Wendland C2 (Dehnen & Aly 2012).
    WendlandC2,
    /// Wendland C4 (Dehnen & Aly 2012).
    WendlandC4,
    /// Wendland C6 (Dehnen & Aly 2012).
    WendlandC6,
    /// Schoenberg M6 quintic spline.
    Quintic,
}

impl KernelKind {
    /// All kernels, in the order of [`KernelKind::NAMES`].
    pub const ALL: [KernelKind; 7] = [
        KernelKind::CubicSpline,
        KernelKind::Gaussian,
        KernelKind::TopHat,
        KernelKind::WendlandC2,
        KernelKind::WendlandC4,
        KernelKind::WendlandC6,
        KernelKind::Quintic,
    ];
    /// The valid kernel names.
    pub const NAMES: [&'static str; 7] = [
        CubicSpline::NAME,
        Gaussian::NAME,
        TopHat::NAME,
        WendlandC2::NAME,
        WendlandC4::NAME,
        WendlandC6::NAME,
        Quintic::NAME,
    ];

    /// Look a kernel up by name; unknown names give [`SphError::UnknownKernel`].
    pub fn from_name(name: &str) -> Result<Self> {
        Self::NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| Self::ALL[i])
            .ok_or_else(|| SphError::UnknownKernel(name.to_string()))
    }

    /// The kernel's name.
    pub fn name(self) -> &'static str {
        with_kernel!(self, K => K::NAME)
    }

    /// Support radius in units of h.
    pub fn support(self) -> f64 {
        with_kernel!(self, K => K::SUPPORT)
    }

    /// Whether the kernel has a non-zero gradient (false for the top-hat).
    pub fn has_gradient(self) -> bool {
        with_kernel!(self, K => K::HAS_GRADIENT)
    }

    /// Normalisation constant `sigma_d`.
    pub fn sigma(self, dim: usize) -> f64 {
        with_kernel!(self, K => K::sigma(dim))
    }

    /// `W(r, h)` in `dim` dimensions.
    pub fn w(self, dim: usize, r: f64, h: f64) -> f64 {
        with_kernel!(self, K => with_dim!(dim, D => K::w::<D>(r, h)))
    }

    /// `dW/dr (r, h)` in `dim` dimensions.
    pub fn dw(self, dim: usize, r: f64, h: f64) -> f64 {
        with_kernel!(self, K => with_dim!(dim, D => K::dw::<D>(r, h)))
    }
}

/// Check that `dim` is 1, 2 or 3.
pub fn check_dim(dim: usize) -> Result<()> {
    if (1..=3).contains(&dim) {
        Ok(())
    } else {
        Err(SphError::invalid("dim", format!("must be 1, 2 or 3, got {dim}")))
    }
}

/// Evaluate `W` (or `dW/dr` when `derivative`) for arrays of `r` and `h` of equal length.
pub fn evaluate(
    kind: KernelKind,
    dim: usize,
    r: &[f64],
    h: &[f64],
    derivative: bool,
) -> Result<Vec<f64>> {
    check_dim(dim)?;
    if r.len() != h.len() {
        return Err(SphError::invalid("h", "must have the same length as r"));
    }
    if let Some(i) = r.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
        return Err(SphError::invalid(
            "r",
            format!("must be finite and >= 0, got r[{i}] = {}", r[i]),
        ));
    }
    if let Some(i) = h.iter().position(|x| !(x.is_finite() && *x > 0.0)) {
        return Err(SphError::invalid(
            "h",
            format!("must be finite and > 0, got h[{i}] = {}", h[i]),
        ));
    }
    let out = with_kernel!(kind, K => with_dim!(dim, D => {
        r.iter()
            .zip(h)
            .map(|(&r, &h)| if derivative { K::dw::<D>(r, h) } else { K::w::<D>(r, h) })
            .collect()
    }));
    Ok(out)
}

/// `with_kernel!(kind, K => expr)`: evaluate `expr` with the type alias `K` bound to the kernel
/// type that `kind` names.
#[macro_export]
macro_rules! with_kernel {
    ($kind:expr, $K:ident => $body:expr) => {{
        use $crate::kernel::*;
        match $kind {
            KernelKind::CubicSpline => {
                type $K = CubicSpline;
                $body
            }
            KernelKind::Gaussian => {
                type $K = Gaussian;
                $body
            }
            KernelKind::TopHat => {
                type $K = TopHat;
                $body
            }
            KernelKind::WendlandC2 => {
                type $K = WendlandC2;
                $body
            }
            KernelKind::WendlandC4 => {
                type $K = WendlandC4;
                $body
            }
            KernelKind::WendlandC6 => {
                type $K = WendlandC6;
                $body
            }
            KernelKind::Quintic => {
                type $K = Quintic;
                $body
            }
        }
    }};
}

/// `with_dim!(dim, D => expr)`: evaluate `expr` with the constant `D` bound to `dim` (1, 2 or 3;
/// anything else is treated as 3, so check it first with [`check_dim`]).
#[macro_export]
macro_rules! with_dim {
    ($dim:expr, $D:ident => $body:expr) => {{
        match $dim {
            1 => {
                const $D: usize = 1;
                $body
            }
            2 => {
                const $D: usize = 2;
                $body
            }
            _ => {
                const $D: usize = 3;
                $body
            }
        }
    }};
}

pub(crate) use {with_dim, with_kernel};

#[cfg(test)]
mod tests;
