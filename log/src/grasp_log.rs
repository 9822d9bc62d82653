//! Writing a complete grasp-candidate log in one call (`graspcue grasps --out`).
//!
//! [`GraspLogInput::write`] writes, at one sim time stamp: the run metadata (`graspcue`), the
//! scenario (metadata `scenario` and the attached file) when given, then `/robot_description`,
//! `/tf_static`, `/tf` (when given), `/scene/markers`, `/camera/points`, `/grasps/candidates` and `/grasps/ranking`
//! (all latched topics).

use std::path::Path;

use crate::error::Result;
use crate::mcap_write::{LogWriter, RunMetadata, WriteSummary, WriterOptions};
use crate::msgs::{
    GraspRanking, MarkerArray, PointCloud2, PoseArray, StringMsg, TFMessage, TransformStamped,
};
use crate::topics;

/// A scenario file to store in the log.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScenarioFile {
    /// File name (e.g. `task2.toml`), used as the attachment name and the metadata `name`.
    pub name: String,
    /// The TOML text.
    pub text: String,
}

/// Everything a grasp log holds.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GraspLogInput {
    /// The URDF (on `/robot_description`).
    pub urdf: String,
    /// Fixed frames (one `TFMessage` on `/tf_static`).
    pub static_transforms: Vec<TransformStamped>,
    /// The robot's moving frames at planning time (one `TFMessage` on `/tf`), if any.
    pub transforms: Option<TFMessage>,
    /// Scene markers (`/scene/markers`).
    pub scene: MarkerArray,
    /// The point cloud (`/camera/points`), e.g. from
    /// [`PointCloud2::from_points_normals`](crate::msgs::PointCloud2::from_points_normals).
    pub cloud: PointCloud2,
    /// Candidate poses (`/grasps/candidates`), in the ranking's order.
    pub candidates: PoseArray,
    /// The ranking (`/grasps/ranking`).
    pub ranking: GraspRanking,
    /// Run metadata (seed, policy, tool version).
    pub run: RunMetadata,
    /// The scenario, if any.
    pub scenario: Option<ScenarioFile>,
    /// Sim time of every message, ns.
    pub stamp_nanos: u64,
}

impl GraspLogInput {
    /// Writes the log to `path` with `options`.
    pub fn write(&self, path: impl AsRef<Path>, options: &WriterOptions) -> Result<WriteSummary> {
        let mut w = LogWriter::create(path, options)?;
        self.write_into(&mut w)?;
        w.finish()
    }

    /// Writes everything into an open writer, each latched message in its own chunk (a trial
    /// log starts with this header and goes on).
    pub fn write_into(&self, w: &mut LogWriter) -> Result<()> {
        let t = self.stamp_nanos;
        w.write_run_metadata(&self.run)?;
        if let Some(s) = &self.scenario {
            w.write_scenario_metadata(&s.name, &s.text)?;
            w.attach_scenario(&s.name, &s.text)?;
        }
        w.write(
            &topics::ROBOT_DESCRIPTION,
            t,
            &StringMsg {
                data: self.urdf.clone(),
            },
        )?;
        w.flush()?;
        w.write(
            &topics::TF_STATIC,
            t,
            &TFMessage {
                transforms: self.static_transforms.clone(),
            },
        )?;
        w.flush()?;
        if let Some(tf) = &self.transforms {
            w.write(&topics::TF, t, tf)?;
            w.flush()?;
        }
        w.write(&topics::SCENE_MARKERS, t, &self.scene)?;
        w.flush()?;
        w.write(&topics::CAMERA_POINTS, t, &self.cloud)?;
        w.flush()?;
        w.write(&topics::GRASP_CANDIDATES, t, &self.candidates)?;
        w.flush()?;
        w.write(&topics::GRASP_RANKING, t, &self.ranking)?;
        w.flush()
    }
}

/// Writes a grasp log with the default options (zstd).
pub fn write_grasp_log(path: impl AsRef<Path>, input: &GraspLogInput) -> Result<WriteSummary> {
    input.write(path, &WriterOptions::default())
}
