//! [`RecordingPlan`]: what a run records and where, opened in one place for every mode.

use super::{ChunkCompression, Profile, RecordError, Recorder, Split, Tap, TopicSelection};
use platoon_model::Scenario;
use std::path::PathBuf;

/// What a run records and where: the file (`--out`, or none with `--no-record`), the topics
/// kept (`--topics`, `--exclude`, `--every`) and where the file splits (`--split-size`,
/// `--split-duration`) and how it encodes them (`--profile`). The fused, lockstep and real-time runs and the bench each describe
/// their recording with one and open it with [`RecordingPlan::open`], the one place a
/// [`Recorder`] is set up.
///
/// ```
/// use platoon_recording::RecordingPlan;
/// let plan = RecordingPlan::default(); // no file
/// let s = platoon_model::Scenario::paper_sim();
/// // no file and nobody tapping the messages: nothing to record
/// assert!(plan.open(&s, "", "fused", None).unwrap().is_none());
/// ```
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecordingPlan {
    /// The MCAP file (its first part when split); `None`: no file.
    pub path: Option<PathBuf>,
    /// What the recording keeps (checked against the topics before the run).
    pub selection: TopicSelection,
    /// When the recording starts a new file.
    pub split: Split,
    /// How the recording encodes its topics.
    pub profile: Profile,
    /// How its chunks are compressed; `None`: the profile's default
    /// ([`ChunkCompression::default_for`]).
    pub compression: Option<ChunkCompression>,
}

impl RecordingPlan {
    /// Every topic, every message, one file at `path`.
    pub fn to_file(path: impl Into<PathBuf>) -> RecordingPlan {
        RecordingPlan {
            path: Some(path.into()),
            ..RecordingPlan::default()
        }
    }

    /// The recorder of a run of `scenario` in `mode` (`scenario_text` is attached to the
    /// file): to the plan's file, with its selection and split; without a file when `tap` (a
    /// live view) is to get the recorder's messages alone; `None` when there is neither.
    pub fn open(
        &self,
        scenario: &Scenario,
        scenario_text: &str,
        mode: &str,
        tap: Option<Box<dyn Tap>>,
    ) -> Result<Option<Recorder>, RecordError> {
        let mut recorder = match (&self.path, &tap) {
            (Some(path), _) => {
                let compression = self
                    .compression
                    .unwrap_or(ChunkCompression::default_for(self.profile));
                let encoding = (self.profile, compression);
                Recorder::create_in(encoding, path, scenario, scenario_text, mode)?
            }
            (None, Some(_)) => Recorder::without_file(scenario, mode, self.profile),
            (None, None) => return Ok(None),
        };
        recorder.select(&self.selection)?;
        recorder.split(self.split)?;
        if let Some(tap) = tap {
            recorder.add_tap(tap);
        }
        Ok(Some(recorder))
    }
}
