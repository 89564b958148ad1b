//! A folder of demonstrations with their observations, as `bladec sim
//! demos` writes it (docs/learn.md): per demo `ID.json` (the trace),
//! `ID.clouds.parquet` (segmented object clouds at the perceived frames)
//! and `ID.truth.parquet` (ground truth there, read only to evaluate).
//! Other files (proprioception, features, frames) are ignored here.

use crate::error::LearnError;
use bladec_demo::observations::{decode_clouds, decode_truth, ObjectCloud, TruthRow, CLOUD_CHANNELS};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One demo's clouds, by perceived frame and object.
#[derive(Clone, Debug)]
pub struct DemoData {
    pub id: String,
    pub trace: PathBuf,
    /// Object name -> type name.
    pub objects: BTreeMap<String, String>,
    /// The trace's initial atoms (static tags among them).
    pub init: Vec<String>,
    /// Perceived frames, ascending.
    pub frames: Vec<u32>,
    /// Object names, the column order of `clouds`.
    pub cloud_objects: Vec<String>,
    /// `clouds[frame index][object index]`.
    pub clouds: Vec<Vec<ObjectCloud>>,
    /// Points per cloud.
    pub points: usize,
}

impl DemoData {
    /// The index of a perceived frame.
    pub fn frame_index(&self, frame: u32) -> Option<usize> {
        self.frames.binary_search(&frame).ok()
    }

    pub fn object_index(&self, name: &str) -> Option<usize> {
        self.cloud_objects.iter().position(|o| o == name)
    }

    /// The ground truth at the perceived frames (`ID.truth.parquet`).
    pub fn truth(&self) -> Result<Vec<TruthRow>, LearnError> {
        let path = sidecar(&self.trace, "truth.parquet");
        let bytes = std::fs::read(&path).map_err(|e| LearnError::at(&path, None, format!("cannot read the ground truth: {e}")))?;
        decode_truth(bytes).map_err(|e| LearnError::at(&path, None, e))
    }
}

/// `dir/ID.json` -> `dir/ID.<suffix>`.
pub fn sidecar(trace: &Path, suffix: &str) -> PathBuf {
    let stem = trace.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    trace.with_file_name(format!("{stem}.{suffix}"))
}

/// The demos of a folder, sorted by file name.
#[derive(Debug, Default)]
pub struct Dataset {
    pub demos: Vec<DemoData>,
    /// Demo traces found without a clouds file beside them.
    pub without_observations: Vec<PathBuf>,
}

impl Dataset {
    /// Reads every demo trace (`*.json`) of `dir` that has clouds beside it.
    pub fn read(dir: &Path) -> Result<Dataset, LearnError> {
        Dataset::read_all(&[dir.to_path_buf()])
    }

    /// Reads folders (every trace in them) and trace files (`ID.json`).
    pub fn read_all(paths: &[PathBuf]) -> Result<Dataset, LearnError> {
        let mut traces = Vec::new();
        for p in paths {
            if p.is_dir() {
                let entries = std::fs::read_dir(p).map_err(|e| LearnError::at(p, None, format!("cannot read the demo folder: {e}")))?;
                let mut found: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "json")).collect();
                found.sort();
                traces.extend(found);
            } else if p.is_file() {
                traces.push(p.clone());
            } else {
                return Err(LearnError::at(p, None, "no such demo folder or file"));
            }
        }
        let dir = paths.first().cloned().unwrap_or_default();
        let dir = dir.as_path();
        let mut out = Dataset::default();
        for trace in traces {
            if !sidecar(&trace, "clouds.parquet").is_file() {
                out.without_observations.push(trace);
                continue;
            }
            out.demos.push(read_demo(&trace)?);
        }
        if out.demos.is_empty() {
            return Err(LearnError::at(dir, None, "no demo here has point clouds (ID.json with ID.clouds.parquet beside it)")
                .help("write demos with observations by `bladec sim demos --scene S --n N --seed K -o DIR` (a scene with a depth camera)"));
        }
        let mut ids = std::collections::BTreeSet::new();
        for d in &out.demos {
            if !ids.insert(d.id.as_str()) {
                return Err(
                    LearnError::at(&d.trace, None, format!("demo id `{}` appears in two files", d.id)).help("demo ids must be unique: labels name demos by id")
                );
            }
        }
        Ok(out)
    }

    /// Demo index by id.
    pub fn by_id(&self) -> BTreeMap<&str, usize> {
        self.demos.iter().enumerate().map(|(i, d)| (d.id.as_str(), i)).collect()
    }
}

fn read_demo(trace: &Path) -> Result<DemoData, LearnError> {
    let text = std::fs::read_to_string(trace).map_err(|e| LearnError::at(trace, None, format!("cannot read the demo: {e}")))?;
    let demo = bladec_demo::parse_demo(&text).map_err(|e| LearnError::at(trace, e.line.map(|l| l as usize), e.to_string()))?;
    let path = sidecar(trace, "clouds.parquet");
    let bytes = std::fs::read(&path).map_err(|e| LearnError::at(&path, None, format!("cannot read the clouds: {e}")))?;
    let frames = decode_clouds(bytes).map_err(|e| LearnError::at(&path, None, e))?;
    let bad = |m: String| LearnError::at(&path, None, m).help("the clouds file must be the one `bladec sim demos` wrote beside this demo");
    let Some(first) = frames.first() else { return Err(bad("the clouds file has no frames".into())) };
    let cloud_objects: Vec<String> = first.clouds.iter().map(|c| c.object.clone()).collect();
    let points = frames.iter().flat_map(|f| &f.clouds).map(|c| c.points.len() / CLOUD_CHANNELS).find(|&n| n > 0).unwrap_or(1);
    let mut out_frames = Vec::new();
    let mut clouds = Vec::new();
    for f in frames {
        if out_frames.last().is_some_and(|&l| l >= f.frame) {
            return Err(bad(format!("frame {} comes after frame {}", f.frame, out_frames.last().copied().unwrap_or(0))));
        }
        if f.frame >= demo.frames {
            return Err(bad(format!("frame {} is past the demo's {} frames", f.frame, demo.frames)));
        }
        let names: Vec<&str> = f.clouds.iter().map(|c| c.object.as_str()).collect();
        if names != cloud_objects.iter().map(String::as_str).collect::<Vec<_>>() {
            return Err(bad(format!("frame {} has clouds of {names:?}, the first frame of {cloud_objects:?}", f.frame)));
        }
        for c in &f.clouds {
            if !c.points.is_empty() && c.points.len() != points * CLOUD_CHANNELS {
                return Err(bad(format!("the cloud of `{}` at frame {} has {} values, others {}", c.object, f.frame, c.points.len(), points * CLOUD_CHANNELS)));
            }
            if c.points.iter().any(|x| !x.is_finite()) {
                return Err(bad(format!("the cloud of `{}` at frame {} has a value that is not a finite number", c.object, f.frame)));
            }
        }
        out_frames.push(f.frame);
        clouds.push(f.clouds);
    }
    Ok(DemoData {
        id: demo.id,
        trace: trace.to_path_buf(),
        objects: demo.objects.unwrap_or_default(),
        init: demo.init,
        frames: out_frames,
        cloud_objects,
        clouds,
        points,
    })
}
