//! `wheelgym._native`: the thin pyo3 binding of env-core.
//!
//! * [`batch::NativeBatch`] (Python `wheelgym._native.Batch`): one env-core batch of any task,
//!   with its output buffers allocated once as numpy arrays that Rust writes in place while
//!   the GIL is released.
//! * [`control`]: controllers by name and `evaluate`'s results as numpy arrays.
//! * [`errors`]: the one place where Rust errors become `wheelgym` exceptions.
//! * [`convert`]: Python config dicts and override values to TOML.
//! * [`fork`]: rebuilding thread pools in a forked child.
//! * [`infos`]: the vector env's episode infos, built in one pass; discrete actions checked.
//! * [`tricycle`]: the tricycle with a caster wheel of §2.1 (`wheelgym.tricycle`).
//! * [`program`]: program motion of §3 and its voltages (`wheelgym.program`).
//!
//! The pythonic layer (gymnasium, SB3 and torchrl adapters, rendering) is the Python package
//! in `py-bindings/python/wheelgym`.

use pyo3::prelude::*;

pub mod batch;
pub mod control;
pub mod convert;
pub mod errors;
pub mod fork;
pub mod infos;
pub mod program;
pub mod server_batch;
pub mod tricycle;

/// The extension module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    fork::install_handler();
    m.add_class::<batch::NativeBatch>()?;
    m.add_class::<server_batch::ServerBatch>()?;
    m.add_class::<server_batch::SampleOwner>()?;
    m.add_function(wrap_pyfunction!(serve, m)?)?;
    m.add_function(wrap_pyfunction!(list_sessions, m)?)?;
    m.add_function(wrap_pyfunction!(batch::env_ids, m)?)?;
    m.add_function(wrap_pyfunction!(batch::config_reference, m)?)?;
    m.add_function(wrap_pyfunction!(batch::simd_level, m)?)?;
    m.add_function(wrap_pyfunction!(infos::episode_infos, m)?)?;
    m.add_function(wrap_pyfunction!(infos::discrete_rows, m)?)?;
    m.add_function(wrap_pyfunction!(program::program_two_quarter_circles, m)?)?;
    m.add_function(wrap_pyfunction!(program::repro_checks, m)?)?;
    m.add_function(wrap_pyfunction!(program::free_motion_run, m)?)?;
    m.add_function(wrap_pyfunction!(program::free_motion_exponents, m)?)?;
    m.add_function(wrap_pyfunction!(program::free_motion_abscissa, m)?)?;
    m.add_function(wrap_pyfunction!(program::free_motion_path, m)?)?;
    m.add_function(wrap_pyfunction!(program::realized_scales, m)?)?;
    m.add_function(wrap_pyfunction!(program::gyrowheel_tilt_run, m)?)?;
    m.add_function(wrap_pyfunction!(tricycle::tricycle_coefficients, m)?)?;
    m.add_function(wrap_pyfunction!(tricycle::tricycle_simulate, m)?)?;
    m.add_function(wrap_pyfunction!(tricycle::tricycle_singular_points, m)?)?;
    m.add_function(wrap_pyfunction!(tricycle::tricycle_reduced_trajectories, m)?)?;
    m.add_function(wrap_pyfunction!(tricycle::tricycle_reduced_rhs, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}

/// Runs an env server in this process until SIGINT or SIGTERM (what `python -m
/// wheelgym.server serve` calls; the same server as the `env-server` binary). Installs its
/// own SIGINT/SIGTERM handlers: meant for a process that does nothing else.
#[pyfunction]
#[pyo3(signature = (name="default", max_sessions=16, max_envs=65536, threads=None, max_sessions_per_client=16, max_memory=None))]
fn serve(
    py: Python<'_>,
    name: &str,
    max_sessions: usize,
    max_envs: usize,
    threads: Option<usize>,
    max_sessions_per_client: usize,
    max_memory: Option<u64>,
) -> PyResult<()> {
    env_server::quiet_iceoryx_logs();
    env_server::signals::install();
    let opts = env_server::ServerOptions {
        name: name.into(),
        max_sessions,
        max_envs,
        max_sessions_per_client,
        max_memory,
        threads,
    };
    py.detach(|| env_server::serve(&opts, &env_server::signals::SHUTDOWN))
        .map_err(|e| errors::raise_named("ServerError", e.to_string()))
}

/// The sessions of the server `name` as dicts (id, env, envs, client pid, requests, env-steps).
#[pyfunction]
#[pyo3(signature = (name="default", timeout=5.0))]
fn list_sessions<'py>(py: Python<'py>, name: &str, timeout: f64) -> PyResult<Vec<Bound<'py, pyo3::types::PyDict>>> {
    env_server::quiet_iceoryx_logs();
    let sessions = py
        .detach(|| {
            env_server::client::Control::connect(name, std::time::Duration::from_secs_f64(timeout))
                .and_then(|c| c.list())
        })
        .map_err(server_batch::client_error)?;
    sessions
        .into_iter()
        .map(|s| {
            let d = pyo3::types::PyDict::new(py);
            d.set_item("session", s.session)?;
            d.set_item("env_id", s.env_id)?;
            d.set_item("num_envs", s.num_envs)?;
            d.set_item("client_pid", s.client_pid)?;
            d.set_item("requests", s.requests)?;
            d.set_item("env_steps", s.env_steps)?;
            d.set_item("age_seconds", s.age_seconds)?;
            Ok(d)
        })
        .collect()
}
