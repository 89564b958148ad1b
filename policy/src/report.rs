//! `report.json` of `bladec train policies`: per behavior what it was
//! trained on, how the loss went, and how well it imitates held-out demos
//! next to the constant action that fits the training data best.

use crate::data::{CommandSource, Skipped};
use crate::windows::{Chaining, WindowSpec};
use serde::Serialize;

/// How well a policy's actions match held-out demos' commands.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ActionError {
    /// Held-out frames scored.
    pub frames: usize,
    /// Mean squared error over all command values, in the normalized
    /// action space (`[-1, 1]` per value), of the first `execute` actions.
    pub mse: f64,
    /// The same for the constant action (the training actions' mean).
    pub constant_mse: f64,
    /// Mean absolute error per command value, in command units
    /// (`dx, dy, dz` metres, `dyaw` radians, width metres).
    pub mae: Vec<f64>,
    /// Frames where the done head agrees with the demo (done after the
    /// segment's last command).
    pub done_accuracy: f64,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Counts {
    pub train: usize,
    pub held_out: usize,
}

/// One behavior's training.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BehaviorReport {
    pub behavior: String,
    /// Input field templates, in order.
    pub inputs: Vec<String>,
    pub segments: Counts,
    pub frames: Counts,
    pub steps: u64,
    /// Mean training loss of each epoch (noise MSE plus done BCE).
    pub loss: Vec<f64>,
    /// The same measure on (up to `eval_frames` of) the training frames:
    /// how well the policy fits what it was trained on.
    pub fit: ActionError,
    /// `None` when no demo of this behavior was held out.
    pub held_out: Option<ActionError>,
    pub seconds: f64,
    /// The policy file, relative to the output folder.
    pub model: String,
}

/// The whole run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    pub domain: String,
    pub demos: Counts,
    pub seed: u64,
    pub epochs: usize,
    pub device: String,
    pub chaining: Chaining,
    pub window: WindowSpec,
    pub train_steps: usize,
    pub sampling_steps: usize,
    /// `sample` or `epsilon`.
    pub prediction: String,
    pub execute: usize,
    pub commands: CommandSource,
    pub behaviors: Vec<BehaviorReport>,
    /// Segments re-segmentation could not place, or too short to train on.
    pub skipped: Vec<Skipped>,
    pub seconds: f64,
}
