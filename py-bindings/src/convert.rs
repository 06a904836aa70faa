//! Python values to TOML, for config dicts and overrides.

use crate::errors::config_message;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// A Python value (dict, list, tuple, bool, int, float, str) as a TOML value; `path` names it
/// in errors.
pub fn to_toml(value: &Bound<'_, PyAny>, path: &str) -> PyResult<toml::Value> {
    if value.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(value.extract()?));
    }
    if value.is_instance_of::<PyInt>() {
        return match value.extract::<i64>() {
            Ok(i) => Ok(toml::Value::Integer(i)),
            Err(_) => Err(config_message(format!("{path}: integer {value} does not fit in 64 bits"))),
        };
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(value.extract()?));
    }
    if let Ok(s) = value.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_str()?.to_owned()));
    }
    if let Ok(d) = value.cast::<PyDict>() {
        return Ok(toml::Value::Table(dict_to_table(d, path)?));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for (k, item) in value.try_iter()?.enumerate() {
            items.push(to_toml(&item?, &format!("{path}[{k}]"))?);
        }
        return Ok(toml::Value::Array(items));
    }
    // numpy scalars and anything else float-like or int-like.
    if let Ok(f) = value.call_method0("__float__").and_then(|f| f.extract::<f64>()) {
        if (value.hasattr("is_integer").unwrap_or(false) || value.hasattr("__index__").unwrap_or(false))
            && let Ok(i) = value.call_method0("__index__").and_then(|i| i.extract::<i64>())
        {
            return Ok(toml::Value::Integer(i));
        }
        return Ok(toml::Value::Float(f));
    }
    let type_name = value.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
    Err(config_message(format!(
        "{path}: expected a number, bool, string, list or dict, got {type_name} {}",
        value.repr().map(|r| r.to_string()).unwrap_or_default()
    )))
}

/// A Python dict with string keys as a TOML table.
pub fn dict_to_table(d: &Bound<'_, PyDict>, path: &str) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, v) in d.iter() {
        let key: String = k.extract().map_err(|_| {
            config_message(format!("{}: keys must be strings, got {k}", if path.is_empty() { "config" } else { path }))
        })?;
        let child = if path.is_empty() { key.clone() } else { format!("{path}.{key}") };
        t.insert(key, to_toml(&v, &child)?);
    }
    Ok(t)
}
