//! `wheelgym._native`: the thin pyo3 binding of env-core.
//!
//! * [`batch::NativeBatch`] (Python `wheelgym._native.Batch`): one env-core batch of any task,
//!   with its output buffers allocated once as numpy arrays that Rust writes in place while
//!   the GIL is released.
//! * [`errors`]: the one place where Rust errors become `wheelgym` exceptions.
//! * [`convert`]: Python config dicts and override values to TOML.
//! * [`fork`]: rebuilding thread pools in a forked child.
//!
//! The pythonic layer (gymnasium, SB3 and torchrl adapters, rendering) is the Python package
//! in `py-bindings/python/wheelgym`.

use pyo3::prelude::*;

pub mod batch;
pub mod convert;
pub mod errors;
pub mod fork;

/// The extension module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    fork::install_handler();
    m.add_class::<batch::NativeBatch>()?;
    m.add_function(wrap_pyfunction!(batch::env_ids, m)?)?;
    m.add_function(wrap_pyfunction!(batch::config_reference, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
