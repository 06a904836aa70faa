//! Rust errors to `wheelgym` exceptions, in one place.
//!
//! The hierarchy lives in Python (`wheelgym/errors.py`), where `ActionError` can also be a
//! `ValueError`; here we only look the classes up, once.

use env_core::batch::BatchError;
use env_core::config::ConfigError;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;

static CONFIG_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static ACTION_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static WHEELGYM_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

fn raise(cell: &'static PyOnceLock<Py<PyType>>, name: &str, message: String) -> PyErr {
    Python::attach(|py| match cell.import(py, "wheelgym.errors", name) {
        Ok(class) => PyErr::from_type(class.clone(), message),
        Err(e) => PyRuntimeError::new_err(format!("{message} (and wheelgym.errors.{name} could not be imported: {e})")),
    })
}

static SERVER_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// An exception of `wheelgym.errors` by name (`ServerError`, ...).
pub fn raise_named(name: &str, message: String) -> PyErr {
    match name {
        "ServerError" => raise(&SERVER_ERROR, "ServerError", message),
        "ConfigError" => config_message(message),
        "ActionError" => action_error(message),
        _ => wheelgym_error(message),
    }
}

/// A `wheelgym.ConfigError` for a bad key or value.
pub fn config_error(e: &ConfigError) -> PyErr {
    raise(&CONFIG_ERROR, "ConfigError", e.to_string())
}

/// A `wheelgym.ConfigError` with a free message.
pub fn config_message(message: String) -> PyErr {
    raise(&CONFIG_ERROR, "ConfigError", message)
}

/// A `wheelgym.ActionError` (also a `ValueError`).
pub fn action_error(message: String) -> PyErr {
    raise(&ACTION_ERROR, "ActionError", message)
}

/// A `wheelgym.WheelgymError`.
pub fn wheelgym_error(message: String) -> PyErr {
    raise(&WHEELGYM_ERROR, "WheelgymError", message)
}

/// A build error (unknown id, bad config, bad batch size) as the matching exception.
pub fn build_error(e: env_core::registry::BuildError) -> PyErr {
    use env_core::registry::BuildError;
    match e {
        BuildError::UnknownId(m) => config_message(m),
        BuildError::Config(c) => config_error(&c),
        BuildError::Batch(b) => batch_error(b),
        other => config_message(other.to_string()),
    }
}

/// A batch error as the matching exception: bad actions and buffers are `ActionError`s, an
/// env stepped after its episode ended without autoreset is a `WheelgymError`, a batch too
/// large for the memory is a `MemoryError`.
pub fn batch_error(e: BatchError) -> PyErr {
    match e {
        BatchError::InvalidAction { .. }
        | BatchError::InvalidChoice { .. }
        | BatchError::BufferSize { .. }
        | BatchError::EnvIds(_) => action_error(e.to_string()),
        BatchError::Invalid(_) | BatchError::Controller(_) => config_message(e.to_string()),
        BatchError::OutOfMemory { .. } => pyo3::exceptions::PyMemoryError::new_err(e.to_string()),
        _ => wheelgym_error(e.to_string()),
    }
}
