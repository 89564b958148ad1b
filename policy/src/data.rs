//! Training data of behavior policies, from a folder of demos as `bladec sim
//! demos` writes it: per demo `ID.json` (the trace: segments with their
//! behaviors and arguments, and the true contact-primitive stream),
//! `ID.features.jsonl` (the observation's features at every frame:
//! `gripper`, `pose/<object>`, `start/<object>`, `joint/<object>`,
//! `switch/<object>`) and the command issued at every frame.
//!
//! **Observations.** A behavior's policy sees the global features
//! (`gripper`: proprioception) and every feature of its argument objects,
//! by template: `pose/{0}` is the pose of the first argument, whichever
//! object that is. This is low-dimensional object state (poses, joint and
//! switch states) rather than the paper's point clouds: a state estimate
//! is what makes a small policy learnable on a CPU from a few hundred
//! segments, and the network (`network.rs`) makes object positions
//! relative to the gripper's, so what it learns moves with the objects.
//!
//! **Actions.** The command of each frame, `[dx, dy, dz, dyaw, width]`: the
//! end-effector delta and the finger width asked for. Demos that do not log
//! it (a recording of poses only) get the gripper's motion to the next
//! frame instead, which is what the simulator's kinematic gripper executes.
//!
//! **Segments.** Re-segmentation by `:body` fixes each segment on the run
//! of contact primitives its body matches. A controller also has to bring
//! the gripper to its first contact and finish the motion after its last,
//! which the contact stream does not attribute (one `move` carries a lifted
//! block into the drawer across `lift-block-table` and `place-in-drawer`;
//! the `move-to` before a grasp belongs to no body). So a policy segment
//! spans the frames between its neighbours': the boundary between two
//! consecutive segments is the annotated one, clamped to lie between the
//! first segment's last gripper event and the second's first (a run
//! without gripper events counts as one event). Segments share their
//! boundary frame, as the executor's behaviors do. Segments that
//! re-segmentation cannot place are left out and counted.

use bladec_demo::resegment::resegment;
use bladec_demo::{parse_demo, DemoTrace, DomainIndex, PrimitiveCall};
use bladec_learn::LearnError;
use serde::Deserialize;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The feature every object position is made relative to, and its layout.
pub const GRIPPER: &str = "gripper";

/// Values of one command: `[dx, dy, dz, dyaw, width]`.
pub const COMMAND_SIZE: usize = 5;

/// Primitives that change the gripper (the anchors of policy segments).
const GRIPPER_EVENTS: [&str; 4] = ["grasp", "place", "open", "close"];

/// Every frame's features of one demo: a dense table, one row per frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameTable {
    /// Feature names, sorted, with each one's column range.
    pub columns: BTreeMap<String, (usize, usize)>,
    pub width: usize,
    pub frames: usize,
    pub values: Vec<f32>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum Value {
    Many(Vec<f32>),
    /// Anything else (the frame number `t`): not a feature.
    Other(serde::de::IgnoredAny),
}

impl FrameTable {
    /// Parses `ID.features.jsonl`: one JSON object per frame, every frame
    /// with the same array-valued features (scalars, such as the frame
    /// number `t`, are not features).
    pub fn parse_jsonl(text: &str, path: &Path) -> Result<FrameTable, LearnError> {
        let mut columns = BTreeMap::new();
        let mut width = 0;
        let mut values = Vec::new();
        let mut frames = 0;
        for (i, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
            let row: BTreeMap<String, Value> = serde_json::from_str(line).map_err(|e| {
                LearnError::at(path, Some(i + 1), format!("not a features record: {e}"))
                    .help("one JSON object per frame, `{\"gripper\": [..], \"pose/x\": [..]}`")
            })?;
            let row: Vec<(String, Vec<f32>)> = row
                .into_iter()
                .filter_map(|(k, v)| match v {
                    Value::Many(v) => Some((k, v)),
                    Value::Other(_) => None,
                })
                .collect();
            if frames == 0 {
                for (k, v) in &row {
                    columns.insert(k.clone(), (width, v.len()));
                    width += v.len();
                }
            }
            let names: Vec<&String> = row.iter().map(|(k, _)| k).collect();
            if names.len() != columns.len() || names.iter().zip(columns.keys()).any(|(a, b)| *a != b) {
                let first: BTreeSet<&String> = columns.keys().collect();
                let here: BTreeSet<&String> = names.iter().copied().collect();
                let diff: Vec<&&String> = first.symmetric_difference(&here).take(3).collect();
                return Err(LearnError::at(path, Some(i + 1), format!("this frame's features differ from the first frame's: {diff:?}")));
            }
            for (k, v) in row {
                let (_, n) = columns[&k];
                if v.len() != n {
                    return Err(LearnError::at(path, Some(i + 1), format!("feature `{k}` has {} values; the first frame had {n}", v.len())));
                }
                if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
                    return Err(LearnError::at(path, Some(i + 1), format!("feature `{k}` holds {bad}")));
                }
                values.extend(v);
            }
            frames += 1;
        }
        if frames == 0 {
            return Err(LearnError::at(path, None, "no frames"));
        }
        Ok(FrameTable { columns, width, frames, values })
    }

    pub fn get(&self, frame: usize, name: &str) -> Option<&[f32]> {
        let &(at, n) = self.columns.get(name)?;
        let row = frame.checked_mul(self.width)?;
        self.values.get(row + at..row + at + n)
    }
}

/// Where a demo's actions come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandSource {
    /// The commands the demonstrator issued, as logged.
    Logged,
    /// The gripper's motion to the next frame.
    GripperMotion,
}

/// One demo, read.
#[derive(Clone, Debug)]
pub struct Demo {
    pub id: String,
    pub path: PathBuf,
    pub trace: DemoTrace,
    pub table: FrameTable,
    /// The command issued at frames `0..frames - 1` (it produced the next frame).
    pub commands: Vec<[f32; COMMAND_SIZE]>,
    pub command_source: CommandSource,
}

/// `dir/ID.json` -> `dir/ID.<suffix>`.
pub fn sidecar(trace: &Path, suffix: &str) -> PathBuf {
    let stem = trace.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    trace.with_file_name(format!("{stem}.{suffix}"))
}

fn wrap(a: f32) -> f32 {
    let tau = std::f32::consts::TAU;
    (a + std::f32::consts::PI).rem_euclid(tau) - std::f32::consts::PI
}

/// The gripper's motion from each frame to the next as commands.
fn motion_commands(table: &FrameTable, path: &Path) -> Result<Vec<[f32; COMMAND_SIZE]>, LearnError> {
    let mut out = Vec::with_capacity(table.frames.saturating_sub(1));
    for f in 0..table.frames.saturating_sub(1) {
        let (Some(a), Some(b)) = (table.get(f, GRIPPER), table.get(f + 1, GRIPPER)) else {
            return Err(LearnError::at(path, None, format!("the demo has no `{GRIPPER}` feature to take its actions from"))
                .help("each frame needs `gripper` = [x, y, z, yaw, width, ...]"));
        };
        if a.len() < 5 {
            return Err(LearnError::at(path, Some(f + 1), format!("`{GRIPPER}` has {} values; [x, y, z, yaw, width] are needed", a.len())));
        }
        out.push([b[0] - a[0], b[1] - a[1], b[2] - a[2], wrap(b[3] - a[3]), b[4]]);
    }
    Ok(out)
}

impl Demo {
    /// Reads the trace at `path` and its features beside it.
    pub fn read(path: &Path) -> Result<Demo, LearnError> {
        let text = std::fs::read_to_string(path).map_err(|e| LearnError::at(path, None, format!("cannot read the demo: {e}")))?;
        let trace = parse_demo(&text).map_err(|e| LearnError::at(path, e.line.map(|l| l as usize), e.to_string()))?;
        let fpath = sidecar(path, "features.jsonl");
        let ftext = std::fs::read_to_string(&fpath).map_err(|e| {
            LearnError::at(&fpath, None, format!("cannot read the demo's features: {e}"))
                .help("`bladec sim demos` writes ID.features.jsonl beside each ID.json")
        })?;
        let table = FrameTable::parse_jsonl(&ftext, &fpath)?;
        if table.frames != trace.frames as usize {
            return Err(LearnError::at(&fpath, None, format!("{} frames of features for a demo of {} frames", table.frames, trace.frames)));
        }
        let commands = motion_commands(&table, &fpath)?;
        Ok(Demo { id: trace.id.clone(), path: path.to_path_buf(), trace, table, commands, command_source: CommandSource::GripperMotion })
    }
}

/// The demo traces of a folder (`*.json` beside their features), sorted.
pub fn demo_files(dir: &Path) -> Result<Vec<PathBuf>, LearnError> {
    let entries = std::fs::read_dir(dir).map_err(|e| LearnError::at(dir, None, format!("cannot read the demo folder: {e}")))?;
    let mut out: Vec<PathBuf> =
        entries.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "json") && bladec_demo::is_demo_file_name(p)).collect();
    out.sort();
    if out.is_empty() {
        return Err(LearnError::at(dir, None, "no demo traces (ID.json) in this folder").help("make some with `bladec sim demos --n 100 -o DIR`"));
    }
    Ok(out)
}

/// The frames one behavior call covers in a demo, `start..=end`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PolicySegment {
    pub behavior: String,
    pub args: Vec<String>,
    pub start: u32,
    pub end: u32,
}

/// A segment left out of training, and why.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Skipped {
    pub demo: String,
    pub segment: u32,
    pub behavior: String,
    pub reason: String,
}

/// The frame range of a run's gripper events (or of the whole run).
fn anchors(run: &[PrimitiveCall]) -> Option<(u32, u32)> {
    let events: Vec<&PrimitiveCall> = run.iter().filter(|p| GRIPPER_EVENTS.iter().any(|e| p.name.eq_ignore_ascii_case(e))).collect();
    let span = if events.is_empty() { run.iter().collect() } else { events };
    Some((span.first()?.start, span.last()?.end))
}

/// The policy segments of a demo (see the module comment).
pub fn policy_segments(ix: &DomainIndex, demo: &DemoTrace) -> Result<(Vec<PolicySegment>, Vec<Skipped>), LearnError> {
    let r = resegment(ix, demo, &[]).map_err(|e| LearnError::new(format!("demo {}: {e}", demo.id)))?;
    let unmatched: BTreeSet<u32> = r.unmatched.iter().map(|u| u.segment).collect();
    let mut skipped: Vec<Skipped> =
        r.unmatched.iter().map(|u| Skipped { demo: demo.id.clone(), segment: u.segment, behavior: u.behavior.clone(), reason: u.reason.clone() }).collect();
    let last_frame = demo.frames.saturating_sub(1);
    // Per segment: its anchor frames, when re-segmentation placed it.
    let anchor: Vec<Option<(u32, u32)>> = r
        .demo
        .segments
        .iter()
        .enumerate()
        .map(|(i, s)| if unmatched.contains(&(i as u32)) { None } else { s.primitives.as_deref().and_then(anchors) })
        .collect();
    let n = demo.segments.len();
    let mut out = Vec::new();
    for i in 0..n {
        let Some((lo, hi)) = anchor[i] else { continue };
        let rough = &demo.segments[i];
        let start = match i.checked_sub(1).and_then(|p| anchor[p].map(|a| (p, a))) {
            Some((p, (_, prev_hi))) => boundary(&demo.segments[p], rough, prev_hi, lo),
            None => rough.start.min(lo.saturating_sub(1)),
        };
        let end = match anchor.get(i + 1).copied().flatten() {
            Some((next_lo, _)) => boundary(rough, &demo.segments[i + 1], hi, next_lo),
            None => rough.end.clamp(hi, last_frame.max(hi)),
        };
        if end <= start {
            skipped.push(Skipped { demo: demo.id.clone(), segment: i as u32, behavior: rough.behavior.clone(), reason: "it spans no command".into() });
            continue;
        }
        out.push(PolicySegment {
            behavior: rough.behavior.to_ascii_lowercase(),
            args: rough.args.iter().map(|a| a.to_ascii_lowercase()).collect(),
            start,
            end,
        });
    }
    Ok((out, skipped))
}

/// The frame where one segment hands over to the next: the annotated
/// boundary, no earlier than the first one's last event frame `hi` (its
/// command was issued the frame before) and before the second one's first
/// event frame `lo` (whose command it must issue).
fn boundary(a: &bladec_demo::Segment, b: &bladec_demo::Segment, hi: u32, lo: u32) -> u32 {
    let annotated = (a.end + b.start) / 2;
    annotated.clamp(hi, lo.saturating_sub(1).max(hi))
}

/// One policy segment's numbers: the observation vectors of the frames
/// from `first` (up to the history window before `start`) to `end`, and
/// the commands issued at `start..end`.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentData {
    pub demo: String,
    pub first: u32,
    pub start: u32,
    pub end: u32,
    /// `(end - first + 1) x obs_size`.
    pub obs: Vec<f32>,
    /// `(end - start) x COMMAND_SIZE`.
    pub actions: Vec<f32>,
}

impl SegmentData {
    /// The observation of absolute frame `f` (`first <= f <= end`).
    pub fn obs_at(&self, f: u32, obs_size: usize) -> &[f32] {
        let i = (f - self.first) as usize * obs_size;
        &self.obs[i..i + obs_size]
    }

    /// The command issued at absolute frame `f` (`start <= f < end`).
    pub fn action_at(&self, f: u32) -> &[f32] {
        let i = (f - self.start) as usize * COMMAND_SIZE;
        &self.actions[i..i + COMMAND_SIZE]
    }
}

/// One behavior's training data.
#[derive(Clone, Debug, PartialEq)]
pub struct BehaviorData {
    pub behavior: String,
    /// Input field templates (`gripper`, `pose/{0}`, ...), in order, with sizes.
    pub fields: Vec<(String, usize)>,
    pub obs_size: usize,
    pub segments: Vec<SegmentData>,
}

impl BehaviorData {
    pub fn frames(&self) -> usize {
        self.segments.iter().map(|s| (s.end - s.start + 1) as usize).sum()
    }
}

/// The templates of `demo`'s features for these arguments: global features
/// as they are, `kind/<argument k>` as `kind/{k}`.
fn templates(table: &FrameTable, args: &[String]) -> BTreeMap<String, usize> {
    let mut out = BTreeMap::new();
    for (name, &(_, n)) in &table.columns {
        match name.split_once('/') {
            None => {
                out.insert(name.clone(), n);
            }
            Some((kind, object)) => {
                if let Some(k) = args.iter().position(|a| a == object) {
                    out.insert(format!("{kind}/{{{k}}}"), n);
                }
            }
        }
    }
    out
}

/// The field order: global features first, then each argument's, each sorted.
fn field_order(fields: &BTreeMap<String, usize>) -> Vec<(String, usize)> {
    let arg_of = |t: &str| t.split_once("/{").and_then(|(_, k)| k.trim_end_matches('}').parse::<usize>().ok());
    let mut v: Vec<(String, usize)> = fields.iter().map(|(k, &n)| (k.clone(), n)).collect();
    v.sort_by(|a, b| (arg_of(&a.0).map_or(0, |k| k + 1), &a.0).cmp(&(arg_of(&b.0).map_or(0, |k| k + 1), &b.0)));
    v
}

/// The behaviors' training data from `demos`: every policy segment, with
/// the inputs every segment of its behavior has. `window` frames before a
/// segment are kept for its history.
pub fn behavior_data(ix: &DomainIndex, demos: &[Demo], window: u32) -> Result<(Vec<BehaviorData>, Vec<Skipped>), LearnError> {
    let mut by_behavior: BTreeMap<String, Vec<(usize, PolicySegment)>> = BTreeMap::new();
    let mut skipped = Vec::new();
    for (d, demo) in demos.iter().enumerate() {
        let (segs, skip) = policy_segments(ix, &demo.trace).map_err(|e| LearnError { file: Some(demo.path.clone()), ..e })?;
        skipped.extend(skip);
        for s in segs {
            by_behavior.entry(s.behavior.clone()).or_default().push((d, s));
        }
    }
    let mut out = Vec::new();
    for (behavior, segs) in by_behavior {
        // The fields every segment's demo has for its arguments.
        let mut common: Option<BTreeMap<String, usize>> = None;
        for (d, s) in &segs {
            let t = templates(&demos[*d].table, &s.args);
            common = Some(match common {
                None => t,
                Some(c) => c.into_iter().filter(|(k, n)| t.get(k) == Some(n)).collect(),
            });
        }
        let fields = field_order(&common.unwrap_or_default());
        let obs_size = fields.iter().map(|(_, n)| n).sum();
        let mut data = Vec::new();
        for (d, s) in &segs {
            let demo = &demos[*d];
            let first = s.start.saturating_sub(window);
            let mut obs = Vec::with_capacity((s.end - first + 1) as usize * obs_size);
            for f in first..=s.end {
                for (t, _) in &fields {
                    let name = bladec_runtime::manifest::instantiate(t, &s.args);
                    let v = demo.table.get(f as usize, &name).ok_or_else(|| LearnError::at(&demo.path, None, format!("frame {f} has no `{name}`")))?;
                    obs.extend_from_slice(v);
                }
            }
            let mut actions = Vec::with_capacity((s.end - s.start) as usize * COMMAND_SIZE);
            for f in s.start..s.end {
                let c = demo.commands.get(f as usize).ok_or_else(|| LearnError::at(&demo.path, None, format!("no command at frame {f}")))?;
                actions.extend_from_slice(c);
            }
            data.push(SegmentData { demo: demo.id.clone(), first, start: s.start, end: s.end, obs, actions });
        }
        out.push(BehaviorData { behavior, fields, obs_size, segments: data });
    }
    Ok((out, skipped))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seg(behavior: &str, start: u32, end: u32, prims: &[(&str, u32, u32)]) -> bladec_demo::Segment {
        bladec_demo::Segment {
            behavior: behavior.into(),
            args: vec![],
            start,
            end,
            primitives: Some(prims.iter().map(|&(n, s, e)| PrimitiveCall { name: n.into(), args: vec![], start: s, end: e }).collect()),
            ..bladec_demo::Segment::default()
        }
    }

    #[test]
    fn boundaries_are_annotated_but_kept_between_gripper_events() {
        // lift (grasp 247-249, move 250-316) then place (place 317-319):
        // the annotated boundary 274/275 lies inside the shared move.
        let lift = seg("lift", 232, 274, &[("grasp", 247, 249), ("move", 250, 316)]);
        let place = seg("place", 275, 344, &[("place", 317, 319)]);
        assert_eq!(anchors(lift.primitives.as_deref().unwrap_or_default()), Some((247, 249)));
        assert_eq!(boundary(&lift, &place, 249, 317), 274);
        // An annotation far off is pulled back between the events.
        let late = seg("place", 400, 420, &[("place", 317, 319)]);
        let lift_late = seg("lift", 232, 400, &[("grasp", 247, 249), ("move", 250, 316)]);
        assert_eq!(boundary(&lift_late, &late, 249, 317), 316);
        let early = seg("lift", 100, 120, &[("grasp", 247, 249)]);
        assert_eq!(boundary(&early, &place, 249, 317), 249);
    }

    #[test]
    fn feature_tables_parse_and_bad_rows_are_located() {
        let p = Path::new("d.features.jsonl");
        let t = FrameTable::parse_jsonl("{\"gripper\":[1,2],\"pose/a\":[3],\"t\":0}\n{\"gripper\":[4,5],\"pose/a\":[6],\"t\":1}\n", p).expect("parses");
        assert_eq!((t.frames, t.width), (2, 3));
        assert_eq!(t.get(1, "gripper"), Some(&[4.0, 5.0][..]));
        assert_eq!(t.get(1, "pose/a"), Some(&[6.0][..]));
        assert_eq!(t.get(2, "pose/a"), None);
        let e = FrameTable::parse_jsonl("{\"gripper\":[1,2]}\n{\"gripper\":[1]}\n", p).expect_err("short");
        assert_eq!(e.to_string(), "d.features.jsonl:2: feature `gripper` has 1 values; the first frame had 2");
        let e = FrameTable::parse_jsonl("{\"gripper\":[1,2]}\n{\"pose/b\":[1]}\n", p).expect_err("other keys");
        assert!(e.to_string().starts_with("d.features.jsonl:2: this frame's features differ"), "{e}");
        let e = FrameTable::parse_jsonl("{\"gripper\":[1,2]}\nnot json\n", p).expect_err("syntax");
        assert!(e.to_string().starts_with("d.features.jsonl:2: not a features record"), "{e}");
    }

    #[test]
    fn templates_name_arguments_by_position_and_globals_come_first() {
        let p = Path::new("x");
        let t =
            FrameTable::parse_jsonl("{\"gripper\":[0,0,0,0,0,0],\"pose/b\":[1,1,1,1],\"pose/d\":[2,2,2,2],\"joint/d\":[0.1],\"pose/other\":[9,9,9,9]}\n", p)
                .expect("parses");
        let got = field_order(&templates(&t, &["b".into(), "d".into()]));
        let names: Vec<&str> = got.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["gripper", "pose/{0}", "joint/{1}", "pose/{1}"]);
    }
}
