//! The children's stderr as log records. A child logs with `tracing` in the form
//! `LEVEL target: file:line: message`; anything else on its stderr (a panic message, a stray
//! print) is an error of that process.

use platoon_model::sink::LogLine;

/// Foxglove log levels.
const DEBUG: u8 = 1;
const INFO: u8 = 2;
const WARNING: u8 = 3;
const ERROR: u8 = 4;

/// Parses one stderr line of `process`; `name` is filled with `process/target`.
pub(crate) fn parse_log_line<'a>(
    process: &'a str,
    line: &'a str,
    name: &'a mut String,
) -> LogLine<'a> {
    name.clear();
    let stray = LogLine {
        level: ERROR,
        name: process,
        file: "",
        line: 0,
        message: line,
    };
    let trimmed = line.trim_start();
    let Some((level_word, rest)) = trimmed.split_once(' ') else {
        return stray;
    };
    let level = match level_word {
        "TRACE" | "DEBUG" => DEBUG,
        "INFO" => INFO,
        "WARN" => WARNING,
        "ERROR" => ERROR,
        _ => return stray,
    };
    let rest = rest.trim_start();
    let Some((target, rest)) = rest.split_once(": ") else {
        return stray;
    };
    if target.contains(' ') {
        return stray;
    }
    // `file:line: message`, when the subscriber writes the location
    let (file, line_no, message) = match rest.split_once(": ") {
        Some((location, message)) => match location.rsplit_once(':') {
            Some((file, n)) if !file.contains(' ') => match n.parse::<u32>() {
                Ok(n) => (file, n, message),
                Err(_) => ("", 0, rest),
            },
            _ => ("", 0, rest),
        },
        None => ("", 0, rest),
    };
    name.push_str(process);
    name.push('/');
    name.push_str(target);
    LogLine {
        level,
        name: name.as_str(),
        file,
        line: line_no,
        message: strip_prefix(message, process),
    }
}

/// Drops a repeated `process: ` (or `vehicle-agent 3: `) at the start of a message.
fn strip_prefix<'a>(message: &'a str, process: &str) -> &'a str {
    let base = process.split(' ').next().unwrap_or(process);
    for p in [process, base] {
        if let Some(rest) = message.strip_prefix(p).and_then(|r| r.strip_prefix(": ")) {
            return rest;
        }
    }
    message
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracing_lines_keep_level_target_file_and_line_and_lose_repeated_prefixes() {
        let mut name = String::new();
        let l = parse_log_line(
            "plant",
            "INFO plant::process: plant/src/process.rs:233: plant: all agents connected vehicles=7",
            &mut name,
        );
        assert_eq!(l.level, INFO);
        assert_eq!(l.name, "plant/plant::process");
        assert_eq!((l.file, l.line), ("plant/src/process.rs", 233));
        assert_eq!(l.message, "all agents connected vehicles=7");
        let mut name = String::new();
        let w = parse_log_line("vehicle-agent 3", " WARN vehicle_agent: late", &mut name);
        assert_eq!(
            (w.level, w.name, w.file, w.message),
            (WARNING, "vehicle-agent 3/vehicle_agent", "", "late")
        );
    }

    #[test]
    fn regression_a_panic_on_stderr_is_an_error_not_info() {
        let mut name = String::new();
        for line in [
            "thread 'main' panicked at vehicle-agent/src/process.rs:201:13:",
            "note: run with `RUST_BACKTRACE=1` environment variable to display a backtrace",
            "",
        ] {
            let l = parse_log_line("vehicle-agent 2", line, &mut name);
            assert_eq!(l.level, ERROR, "{line}");
            assert_eq!(l.name, "vehicle-agent 2");
            assert_eq!(l.message, line);
        }
    }
}
