//! The names of a split recording's parts (`run --split-size`, `--split-duration`): part `k` of
//! `NAME.mcap` is `NAME_k.mcap` beside it ([`part_path`]), as the writer names them, and the
//! parts a name stands for ([`split_parts_of`]), as a reader finds them.

use std::path::{Path, PathBuf};

/// Part `k` of the recording `path`: `NAME_k.EXT` beside it.
pub fn part_path(path: &Path, k: usize) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}_{k}.{}", ext.to_string_lossy()),
        None => format!("{stem}_{k}"),
    };
    path.with_file_name(name)
}

/// The parts of a split recording named by `path`, in order, or `None` when `path` is one
/// file. `path` may be the recording's own name (`NAME.mcap`, when it does not exist and
/// `NAME_0.mcap` does) or any of its parts (`NAME_k.mcap`); the parts are `NAME_0.mcap`,
/// `NAME_1.mcap`, ... as long as they exist.
pub fn split_parts_of(path: &Path) -> Option<Vec<PathBuf>> {
    let base = if path.exists() {
        base_of_part(path)?
    } else {
        path.to_path_buf()
    };
    let first = part_path(&base, 0);
    if !first.is_file() {
        return None;
    }
    let parts: Vec<PathBuf> = (0..)
        .map(|k| part_path(&base, k))
        .take_while(|p| p.is_file())
        .collect();
    Some(parts)
}

/// `NAME.EXT` for a part `NAME_k.EXT` (k a number).
fn base_of_part(path: &Path) -> Option<PathBuf> {
    let stem = path.file_stem()?.to_string_lossy().into_owned();
    let (name, k) = stem.rsplit_once('_')?;
    if name.is_empty() || k.is_empty() || !k.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let base = match path.extension() {
        Some(ext) => format!("{name}.{}", ext.to_string_lossy()),
        None => name.to_string(),
    };
    Some(path.with_file_name(base))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_part_is_named_after_its_recording_and_back() {
        let p = Path::new("/tmp/x/run.mcap");
        for k in [0, 1, 10, 123] {
            let part = part_path(p, k);
            assert_eq!(
                base_of_part(&part).as_deref(),
                Some(p),
                "{}",
                part.display()
            );
        }
        assert_eq!(part_path(Path::new("run"), 3), Path::new("run_3"));
        // names that are not parts
        for name in [
            "run.mcap",
            "run_.mcap",
            "_3.mcap",
            "run_3a.mcap",
            "run_x.mcap",
        ] {
            assert_eq!(base_of_part(Path::new(name)), None, "{name}");
        }
        // an underscore in the name itself
        assert_eq!(
            base_of_part(Path::new("paper_sim_2.mcap")).as_deref(),
            Some(Path::new("paper_sim.mcap"))
        );
    }

    #[test]
    fn the_parts_of_a_split_recording_are_found_from_its_name_or_any_part() {
        let dir = std::env::temp_dir().join(format!("platoon-split-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let base = dir.join("run.mcap");
        for k in 0..3 {
            std::fs::write(part_path(&base, k), b"x").unwrap();
        }
        let want: Vec<PathBuf> = (0..3).map(|k| part_path(&base, k)).collect();
        assert_eq!(split_parts_of(&base).as_ref(), Some(&want));
        assert_eq!(split_parts_of(&part_path(&base, 2)).as_ref(), Some(&want));
        // a file of that name of its own is not a split recording
        std::fs::write(&base, b"x").unwrap();
        assert_eq!(split_parts_of(&base), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
