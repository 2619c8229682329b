//! Atomic file output: write to a temporary file in the target's folder, then rename over the
//! target, so a crash or an error never leaves a half-written file behind.

use std::io::Write;
use std::path::Path;

use crate::OutputError;

/// A buffered, seekable writer to the temporary file.
pub type TempWriter<'a> = std::io::BufWriter<&'a std::fs::File>;

/// Writes `path` atomically through `fill`, which receives a buffered writer to the temporary file.
pub fn write_atomic<F>(path: &Path, fill: F) -> Result<(), OutputError>
where
    F: FnOnce(&mut TempWriter<'_>) -> Result<(), OutputError>,
{
    let dir = parent_dir(path);
    std::fs::create_dir_all(dir).map_err(|e| OutputError::io(path, e))?;
    let temp = tempfile::Builder::new()
        .prefix(".swarmcast-")
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|e| OutputError::io(path, e))?;
    {
        let mut writer = std::io::BufWriter::new(temp.as_file());
        fill(&mut writer)?;
        writer.flush().map_err(|e| OutputError::io(path, e))?;
    }
    temp.as_file()
        .sync_all()
        .map_err(|e| OutputError::io(path, e))?;
    let temp = temp.into_temp_path();
    persist_temp_path(temp, path)
}

/// Checks, before any work, that a file can be written at `path`: it is not a folder, and no
/// folder on its way exists as something else (a regular file). Missing folders are fine (they
/// are created). The error names `path` and what is in the way.
pub fn check_target(path: &Path) -> Result<(), OutputError> {
    let refuse = |reason: String| OutputError::Format {
        file: path.display().to_string(),
        reason,
    };
    if path.is_dir() {
        return Err(refuse("is a folder; give a file name".into()));
    }
    for ancestor in path.ancestors().skip(1) {
        if ancestor.as_os_str().is_empty() {
            break;
        }
        match std::fs::metadata(ancestor) {
            Ok(m) if m.is_dir() => break,
            Ok(_) => {
                return Err(refuse(format!(
                    "`{}` is a file, not a folder",
                    ancestor.display()
                )))
            }
            Err(_) => continue,
        }
    }
    Ok(())
}

/// Atomically writes the bytes `data` to `path`.
pub fn write_bytes_atomic(path: &Path, data: &[u8]) -> Result<(), OutputError> {
    write_atomic(path, |w| {
        w.write_all(data).map_err(|e| OutputError::io(path, e))
    })
}

/// A temporary path beside `path` for writers that need a path rather than a stream (e.g. image
/// encoders); the caller renames it with [`persist_temp_path`].
pub fn temp_path_for(path: &Path) -> Result<tempfile::TempPath, OutputError> {
    let dir = parent_dir(path);
    std::fs::create_dir_all(dir).map_err(|e| OutputError::io(path, e))?;
    let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("tmp");
    let file = tempfile::Builder::new()
        .prefix(".swarmcast-")
        .suffix(&format!(".{extension}"))
        .tempfile_in(dir)
        .map_err(|e| OutputError::io(path, e))?;
    Ok(file.into_temp_path())
}

/// Renames a temporary path over `path`, with the usual `rw-r--r--` permissions (temporary files
/// are created owner-only).
pub fn persist_temp_path(temp: tempfile::TempPath, path: &Path) -> Result<(), OutputError> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&temp, std::fs::Permissions::from_mode(0o644))
            .map_err(|e| OutputError::io(path, e))?;
    }
    temp.persist(path)
        .map_err(|e| OutputError::io(path, e.error))
}

fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}
