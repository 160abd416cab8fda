//! # sphkit-core
//!
//! The physics of sphkit in plain Rust, with no Python in it: SPH kernels, a kd-tree for
//! neighbour search, smoothing lengths and densities, and the hydrodynamics solver.
//!
//! Conventions used throughout:
//! - `h` is the **support radius** of a kernel (`W(r, h) = 0` for `r >= support * h`), and
//!   `q = r / h`. For the compact kernels `support == 1`.
//! - The dimension `D` (1, 2 or 3) is a const generic, so every dimension shares one code path.
//! - Pair quantities use `dx = x_i - x_j`.
//! - Errors are values ([`SphError`]); nothing here panics on bad input.
#![warn(missing_docs)]
// Index loops over the D axes read like the equations; keep them.
#![allow(clippy::needless_range_loop)]

pub mod density;
pub mod domain;
pub mod eos;
pub mod error;
pub mod glass;
pub mod hydro;
pub mod integrate;
pub mod kernel;
pub mod parallel;
pub mod particles;
pub mod render;
pub mod smoothing;
pub mod space;
pub mod sph;
pub mod tree;

pub use error::{Result, SphError};
pub use kernel::{Kernel, KernelKind};
pub use tree::{KdTree, Queries};
