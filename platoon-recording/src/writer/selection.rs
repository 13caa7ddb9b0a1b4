//! Which topics a recording keeps (`--topics`, `--exclude`, `--every`), as rosbag2 lets one
//! choose: lossless is the default; less data is the user's choice, per topic.
//!
//! A pattern is a topic name with `*` (any run of characters, `/` included) and `?` (one
//! character). `--topics` keeps only the topics that match one of its patterns, `--exclude`
//! leaves out those that match, `--every GLOB=N` keeps every N-th message of the topics that
//! match (the 1st, the N+1-th, ...; the last `--every` that matches wins). The ground truth
//! `/plant/truth` and the events `/platoon/events` are thinned only when a pattern names them
//! exactly: a wildcard never takes them. The live view still gets every topic.

use platoon_model::topics::mcap as topic;
use std::collections::BTreeMap;

/// Topics a wildcard never thins: the truth contract and the events.
pub const PROTECTED_TOPICS: [&str; 2] = [topic::TRUTH, topic::EVENTS];

/// Which topics a recording keeps, and how much of each.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TopicSelection {
    /// Keep only the topics that match one of these (none: every topic).
    pub topics: Vec<String>,
    /// Leave out the topics that match one of these.
    pub exclude: Vec<String>,
    /// Keep every N-th message of the topics that match (pattern, N >= 1).
    pub every: Vec<(String, u32)>,
}

/// Why a selection was refused: the option, the pattern and what was wrong.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{option} `{spec}`: {message}")]
pub struct SelectionError {
    pub option: &'static str,
    pub spec: String,
    pub message: String,
}

/// True when `name` matches `pattern` (`*` any run of characters, `?` one character).
pub fn glob_matches(pattern: &str, name: &str) -> bool {
    let (p, n): (Vec<char>, Vec<char>) = (pattern.chars().collect(), name.chars().collect());
    // the classic two-pointer match with one backtrack point
    let (mut i, mut j) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while j < n.len() {
        if i < p.len() && (p[i] == '?' || p[i] == n[j]) {
            i += 1;
            j += 1;
        } else if i < p.len() && p[i] == '*' {
            star = Some((i, j));
            i += 1;
        } else if let Some((si, sj)) = star {
            i = si + 1;
            j = sj + 1;
            star = Some((si, sj + 1));
        } else {
            return false;
        }
    }
    p[i..].iter().all(|&c| c == '*')
}

impl TopicSelection {
    /// True when nothing is left out: the lossless default.
    pub fn is_everything(&self) -> bool {
        self.topics.is_empty() && self.exclude.is_empty() && self.every.is_empty()
    }

    /// `pattern` takes `name`: a protected topic only by its exact name.
    fn takes(pattern: &str, name: &str) -> bool {
        if PROTECTED_TOPICS.contains(&name) {
            pattern == name
        } else {
            glob_matches(pattern, name)
        }
    }

    /// How many messages of `name` make one kept: 1 every message, N every N-th, 0 none.
    pub fn keep_every(&self, name: &str) -> u32 {
        let protected = PROTECTED_TOPICS.contains(&name);
        if !self.topics.is_empty()
            && !protected
            && !self.topics.iter().any(|p| Self::takes(p, name))
        {
            return 0;
        }
        if self.exclude.iter().any(|p| Self::takes(p, name)) {
            return 0;
        }
        self.every
            .iter()
            .rev()
            .find(|(p, _)| Self::takes(p, name))
            .map_or(1, |&(_, n)| n)
    }

    /// Every pattern must take one of `topics` (the recording's): a pattern that takes none is
    /// a typo, refused naming it.
    pub fn check(&self, topics: &[String]) -> Result<(), SelectionError> {
        let lists: [(&'static str, Vec<&str>); 3] = [
            ("--topics", self.topics.iter().map(String::as_str).collect()),
            (
                "--exclude",
                self.exclude.iter().map(String::as_str).collect(),
            ),
            (
                "--every",
                self.every.iter().map(|(p, _)| p.as_str()).collect(),
            ),
        ];
        for (option, patterns) in lists {
            for p in patterns {
                if !topics.iter().any(|t| Self::takes(p, t)) {
                    let hint = if PROTECTED_TOPICS.iter().any(|t| glob_matches(p, t)) {
                        format!(
                            " ({} is thinned only when named exactly)",
                            PROTECTED_TOPICS.join(" and ")
                        )
                    } else {
                        String::new()
                    };
                    return Err(SelectionError {
                        option,
                        spec: p.to_string(),
                        message: format!("it matches no topic of this recording{hint}"),
                    });
                }
            }
        }
        Ok(())
    }

    /// The topics of `topics` this selection thins: topic -> N (0: left out), in topic order.
    pub fn thinned(&self, topics: &[String]) -> BTreeMap<String, u32> {
        topics
            .iter()
            .map(|t| (t.clone(), self.keep_every(t)))
            .filter(|(_, n)| *n != 1)
            .collect()
    }
}

/// Parses `--every GLOB=N`.
pub fn parse_every(spec: &str) -> Result<(String, u32), SelectionError> {
    let refuse = |message: &str| SelectionError {
        option: "--every",
        spec: spec.to_string(),
        message: message.to_string(),
    };
    let (pattern, n) = spec
        .rsplit_once('=')
        .ok_or_else(|| refuse("expected `GLOB=N`, e.g. `/vehicle/*/observer=10`"))?;
    if pattern.is_empty() {
        return Err(refuse("GLOB: expected a topic pattern, got nothing"));
    }
    match n.trim().parse::<u32>() {
        Ok(n) if n >= 1 => Ok((pattern.to_string(), n)),
        _ => Err(refuse(&format!(
            "N: expected a whole number >= 1, got `{}`",
            n.trim()
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_glob_star_takes_any_run_of_characters_and_a_question_mark_one() {
        for (p, n, m) in [
            ("/vehicle/*/observer", "/vehicle/12/observer", true),
            ("/vehicle/*/observer", "/vehicle/1/control", false),
            ("/vehicle/?/sensor", "/vehicle/3/sensor", true),
            ("/vehicle/?/sensor", "/vehicle/12/sensor", false),
            ("*", "/anything/at/all", true),
            ("/tf", "/tf", true),
            ("/tf", "/tf2", false),
            ("*/v2v", "/vehicle/0/v2v", true),
            ("a*b*c", "a_b_b_c", true),
            ("a*b*c", "a_c_b", false),
            ("", "", true),
        ] {
            assert_eq!(glob_matches(p, n), m, "{p} {n}");
        }
    }

    fn topics() -> Vec<String> {
        [
            "/plant/truth",
            "/vehicle/0/sensor",
            "/vehicle/1/observer",
            "/vehicle/2/observer",
            "/platoon/events",
            "/log",
            "/scene",
        ]
        .map(String::from)
        .to_vec()
    }

    #[test]
    fn the_truth_and_the_events_are_thinned_only_when_named_exactly() {
        let s = TopicSelection {
            exclude: vec!["*".into()],
            ..TopicSelection::default()
        };
        assert_eq!(s.keep_every("/plant/truth"), 1);
        assert_eq!(s.keep_every("/platoon/events"), 1);
        assert_eq!(s.keep_every("/scene"), 0);
        let s = TopicSelection {
            topics: vec!["/vehicle/*".into()],
            every: vec![("/plant/truth".into(), 10)],
            ..TopicSelection::default()
        };
        assert_eq!(s.keep_every("/plant/truth"), 10);
        assert_eq!(s.keep_every("/platoon/events"), 1);
        assert_eq!(s.keep_every("/vehicle/3/control"), 1);
        assert_eq!(s.keep_every("/log"), 0);
    }

    #[test]
    fn the_last_every_that_matches_wins_and_exclude_beats_every() {
        let s = TopicSelection {
            exclude: vec!["/vehicle/2/*".into()],
            every: vec![("/vehicle/*".into(), 5), ("/vehicle/1/*".into(), 2)],
            ..TopicSelection::default()
        };
        assert_eq!(s.keep_every("/vehicle/1/observer"), 2);
        assert_eq!(s.keep_every("/vehicle/0/sensor"), 5);
        assert_eq!(s.keep_every("/vehicle/2/observer"), 0);
        assert_eq!(
            s.thinned(&topics()),
            BTreeMap::from([
                ("/vehicle/0/sensor".to_string(), 5),
                ("/vehicle/1/observer".to_string(), 2),
                ("/vehicle/2/observer".to_string(), 0),
            ])
        );
        assert!(TopicSelection::default().is_everything());
        assert!(TopicSelection::default().thinned(&topics()).is_empty());
    }

    #[test]
    fn a_pattern_that_takes_no_topic_or_a_bad_every_is_refused_naming_it() {
        let s = TopicSelection {
            exclude: vec!["/vehicle/*/observr".into()],
            ..TopicSelection::default()
        };
        assert_eq!(
            s.check(&topics()).unwrap_err().to_string(),
            "--exclude `/vehicle/*/observr`: it matches no topic of this recording"
        );
        let s = TopicSelection {
            every: vec![("/plant/*".into(), 2)],
            ..TopicSelection::default()
        };
        let e = s.check(&topics()).unwrap_err().to_string();
        assert!(e.contains("thinned only when named exactly"), "{e}");
        assert_eq!(parse_every("/tf=3").unwrap(), ("/tf".to_string(), 3));
        for (spec, part) in [
            ("/tf", "expected `GLOB=N`"),
            ("/tf=0", "N: "),
            ("=2", "GLOB: "),
            ("/tf=x", "N: "),
        ] {
            let e = parse_every(spec).unwrap_err().to_string();
            assert!(e.starts_with(&format!("--every `{spec}`: {part}")), "{e}");
        }
    }
}
