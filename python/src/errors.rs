//! The library's errors as Python exceptions: data that does not fit (a shape, a NaN, an
//! unknown setting, a file that is not a model) is a `ValueError` carrying the library's own
//! message; a file that cannot be read or written is an `OSError` of the matching kind
//! (`FileNotFoundError`, `PermissionError`, ...) that names the path.

use pyo3::exceptions::PyValueError;
use pyo3::PyErr;
use std::fmt::Display;
use std::path::Path;

/// A `ValueError` with `error`'s message.
pub fn value_error(error: impl Display) -> PyErr {
    PyValueError::new_err(error.to_string())
}

/// A `ValueError` naming the file the message is about.
pub fn file_value_error(path: &Path, error: impl Display) -> PyErr {
    PyValueError::new_err(format!("{}: {error}", path.display()))
}

/// The `OSError` of `error`'s kind, its message naming `path`.
pub fn io_error(path: &Path, error: std::io::Error) -> PyErr {
    PyErr::from(std::io::Error::new(error.kind(), format!("{}: {error}", path.display())))
}

/// A file's text.
pub fn read_text(path: &Path) -> Result<String, PyErr> {
    std::fs::read_to_string(path).map_err(|e| io_error(path, e))
}

/// Writes `text` to a temporary file beside `path` and renames it over `path`, so that a
/// reader never sees half a file and a failed write leaves the old one.
pub fn write_atomic(path: &Path, text: &str) -> Result<(), PyErr> {
    let mut temporary = path.as_os_str().to_owned();
    temporary.push(format!(".tmp-{}", std::process::id()));
    let temporary = std::path::PathBuf::from(temporary);
    std::fs::write(&temporary, text).and_then(|()| std::fs::rename(&temporary, path)).map_err(|e| {
        let _ = std::fs::remove_file(&temporary);
        io_error(path, e)
    })
}
