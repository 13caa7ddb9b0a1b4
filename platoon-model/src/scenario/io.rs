//! Reading a scenario file: a regular file of bounded size, in UTF-8, refused without reading
//! when it is a FIFO or a device.

use super::error::ScenarioError;
use std::path::Path;

/// The largest scenario file that is read [bytes] (the paper's scenarios are about 5 KB).
pub const MAX_SCENARIO_FILE_BYTES: u64 = 1 << 20;

/// What a file that is not a regular file is, for messages (`otherwise` when it is none of
/// directory, symbolic link, device, FIFO or socket).
pub fn file_kind(ft: &std::fs::FileType, otherwise: &'static str) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if ft.is_dir() {
        "a directory"
    } else if ft.is_symlink() {
        "a symbolic link"
    } else if ft.is_char_device() {
        "a character device"
    } else if ft.is_block_device() {
        "a block device"
    } else if ft.is_fifo() {
        "a FIFO"
    } else if ft.is_socket() {
        "a socket"
    } else {
        otherwise
    }
}

/// Reads a scenario file: a regular file (symbolic links followed) of at most
/// [`MAX_SCENARIO_FILE_BYTES`], in UTF-8. A FIFO or device is refused without reading from it.
pub fn read_scenario_file(path: &Path) -> Result<String, ScenarioError> {
    use std::io::Read;
    use std::os::unix::fs::OpenOptionsExt;
    let label = path.display().to_string();
    let read_err = |source| ScenarioError::Read {
        path: label.clone(),
        source,
    };
    // O_NONBLOCK: opening a FIFO must not wait for a writer
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(read_err)?;
    let meta = file.metadata().map_err(read_err)?;
    let ft = meta.file_type();
    if !ft.is_file() {
        let what = file_kind(&ft, "not a file");
        return Err(ScenarioError::NotAFile { path: label, what });
    }
    let too_large = |bytes| ScenarioError::TooLarge {
        path: label.clone(),
        bytes,
        limit: MAX_SCENARIO_FILE_BYTES,
    };
    if meta.len() > MAX_SCENARIO_FILE_BYTES {
        return Err(too_large(meta.len()));
    }
    let mut text = String::new();
    // a file that grows while it is read stops at the limit too
    file.take(MAX_SCENARIO_FILE_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(read_err)?;
    if text.len() as u64 > MAX_SCENARIO_FILE_BYTES {
        return Err(too_large(text.len() as u64));
    }
    Ok(text)
}
