//! `sphkit._core`: the PyO3 binding of sphkit-core.
//!
//! Each wrapper borrows numpy arrays, checks them, releases the GIL around one core call, and
//! returns new arrays. Core errors become Python exceptions here and nowhere else; a panic in the
//! core is caught and raised as `RuntimeError`, never passed on as a `PanicException`.

use pyo3::prelude::*;

mod domain;
mod errors;
mod glass;
mod kernels;
mod render;
mod sim;
mod sph;
mod tree;

/// Version of the compiled module; `sphkit/__init__.py` refuses to import a mismatched one.
const VERSION: &str = env!("CARGO_PKG_VERSION");

fn build_info() -> String {
    format!(
        "sphkit-core {VERSION} ({} build, rayon threads: {})",
        if cfg!(debug_assertions) { "debug" } else { "release" },
        rayon::current_num_threads()
    )
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", VERSION)?;
    m.add_function(wrap_pyfunction!(py_build_info, m)?)?;
    errors::register(m)?;
    kernels::register(m)?;
    tree::register(m)?;
    sph::register(m)?;
    sim::register(m)?;
    domain::register(m)?;
    glass::register(m)?;
    render::register(m)?;
    Ok(())
}

/// Build information of the compiled core.
#[pyfunction(name = "build_info")]
fn py_build_info() -> String {
    build_info()
}
